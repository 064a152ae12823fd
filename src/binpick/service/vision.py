"""The service's state: the last look's candidates, the pick handed out, the avoid list and the counts.

:class:`VisionService` is what both front ends (the robot socket and the HTTP API) call. It owns the cell's
camera and the recipe's perception; it never moves the robot (the robot program does, before ``LOOK`` it
takes the arm out of the camera's view). One lock serialises the cell and the state, so requests from any
number of connections see one consistent sequence.

A cycle: :meth:`look` captures and perceives, :meth:`next` hands out the next candidate that has a
reachable pick (pick and stand-off poses planned on the cell), and :meth:`result` takes the robot's report,
which feeds the avoid list (a spot that failed is not handed out again for a few looks) and the counts.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.description import BinRegion, CellDescription
from binpick.cell.interface import Cell, Frame
from binpick.control.suction_pick import SuctionPickConfig, plan_suction_pick
from binpick.errors import CellError
from binpick.geometry.transforms import R_align_z, make_T
from binpick.perception.empty_bin import EmptyBinConfig, EmptyReference, compare_with_reference
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.frame_guard import FrameGuard
from binpick.pipeline.record import RunEvent
from binpick.pipeline.stages import Perceive, StageContext
from binpick.recipes.detect_files import candidate_record, overlay
from binpick.service.codes import Status
from binpick.service.cycle_db import CycleDB
from binpick.service.snapshots import SnapshotStore

__all__ = ["ServiceConfig", "EmptyJudge", "PickHandout", "LookResult", "VisionService"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ServiceConfig:
    """The service's settings.

    Attributes:
        camera: the camera a look captures.
        max_candidates: at most this many candidates of a look are kept (in perception's order).
        avoid: how spots the robot reported failed are held back (cycles count looks).
        approach_m: the stand-off before the pick, along the surface normal (metres).
        press_m: how far past the surface the pick pose lies (metres).
        history: rows the dashboard and the statistics show.
    """

    camera: str = "overhead"
    max_candidates: int = 32
    avoid: AvoidConfig = field(default_factory=lambda: AvoidConfig(radius_m=0.02, cycles=4, policy="last"))
    approach_m: float = 0.06
    press_m: float = 0.003
    history: int = 50


@dataclass(frozen=True, eq=False)
class EmptyJudge:
    """Whether a look's frame shows the empty bin: its depth against the onboarded empty reference."""

    references: Mapping[str, EmptyReference]
    bin: BinRegion
    cfg: EmptyBinConfig = field(default_factory=EmptyBinConfig)

    def __call__(self, frame: Frame) -> tuple[bool, str]:
        ref = self.references.get(frame.camera)
        if ref is None or frame.depth_m is None:
            return False, f"no empty-bin reference for {frame.camera}"
        empty, why = compare_with_reference(frame.depth_m, frame.T_base_camera, ref, self.bin, self.cfg)
        return bool(empty), why


@dataclass(frozen=True, eq=False)
class PickHandout:
    """A candidate handed to the robot: its pick and stand-off poses (``T_base_tool``, metres), its record."""

    look_id: int
    index: int
    candidate: Candidate
    T_pick: np.ndarray
    T_approach: np.ndarray
    record: dict
    row_id: int | None = None


@dataclass(frozen=True)
class LookResult:
    status: Status
    look_id: int
    candidates: int
    message: str = ""
    capture_ms: float = 0.0
    perception_ms: float = 0.0


def _pose_for(candidate: Candidate, cell: Cell | None, cfg: ServiceConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """``(T_pick, T_approach)`` for a candidate: planned on the cell (reachable, collision-free, in the
    workspace), or straight along the approach without one; None when the cell has no plan."""
    n = candidate.normal_base
    if cell is not None and candidate.tool_kind == "suction":
        plan = plan_suction_pick(cell, candidate.point_base_m, n,
                                 SuctionPickConfig(approach_m=cfg.approach_m, press_m=cfg.press_m))
        return None if plan is None else (plan.T_grasp, plan.T_pre)
    if candidate.tool_kind == "jaw" and candidate.closing_base is not None:
        z = candidate.approach_base
        x = candidate.closing_base - (candidate.closing_base @ z) * z
        R = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
    else:
        R = R_align_z(candidate.approach_base)
    T = make_T(R, candidate.point_base_m)
    if cell is not None:
        T = cell.reachable_tool_pose(T, yaw_search=True)
        if T is None:
            return None
    T_pre = T.copy()
    T_pre[:3, 3] = candidate.point_base_m + cfg.approach_m * n
    return T, T_pre


class VisionService:
    """The service's one state (see the module docstring).

    Args:
        recipe: the recipe's name (records).
        perceive: the recipe's perception (frames → candidates).
        cell: the cell whose camera it captures and on which picks are planned (None: uploaded images only).
        description: the cell's description (snapshots; taken from ``cell`` when None).
        empty: the empty-bin judge (None: a look with no candidates answers ``NO_OBJECTS``).
        cfg: settings.
        db: the cycle database (None: counts in memory only).
        snapshots: where looks are recorded (None: not recorded).
        models: the models' folder, for the records.
    """

    def __init__(self, recipe: str, perceive: Perceive, cell: Cell | None = None,
                 description: CellDescription | None = None, empty: Callable[[Frame], tuple[bool, str]] | None = None,
                 cfg: ServiceConfig = ServiceConfig(), db: CycleDB | None = None,
                 snapshots: SnapshotStore | None = None, models: str = "") -> None:
        self.recipe, self.perceive, self.cell, self.cfg = recipe, perceive, cell, cfg
        self.description = description if description is not None else (cell.describe() if cell else None)
        self.empty, self.db, self.snapshots, self.models = empty, db, snapshots, models
        self.lock = threading.RLock()
        self.avoid = AvoidList(cfg.avoid)
        self.look_id = 0
        self.frame: Frame | None = None
        self.candidates: list[Candidate] = []
        self.records: list[dict] = []
        self.cursor = 0
        self.handed: PickHandout | None = None
        self.look_doc: dict | None = None
        self.counts = {"looks": 0, "picked": 0, "failed": 0, "capture_failed": 0, "detects": 0, "stale_frames": 0}
        self.frame_events: deque[RunEvent] = deque(maxlen=1000)  # frames the guard dropped, newest last
        # captures are checked: a frame with rows repeated from the previous one is dropped and taken again
        self._camera = None if cell is None else FrameGuard(cell, self._on_frame_event)
        self.last_status: Status | None = None
        self.started_unix = time.time()
        self._plan_cell: Cell | None = None
        self._look_row: int | None = None
        self._timings: tuple[float, float, str | None] = (0.0, 0.0, None)

    # ----------------------------------------------------------------- looks
    def look(self, T_base_flange: np.ndarray | None = None) -> LookResult:
        """Capture the camera and perceive; ``T_base_flange`` (the tool pose at capture) places a camera
        mounted on the tool."""
        with self.lock:
            if self.cell is None:
                return LookResult(Status.CAPTURE_FAILED, self.look_id, 0, "no camera: the service runs on uploads")
            self.look_id += 1
            self.counts["looks"] += 1
            self.handed = None
            t0 = time.perf_counter()
            try:
                frame = self._camera.capture(self.cfg.camera)
            except CellError as e:
                self.counts["capture_failed"] += 1
                self._record_empty_look("capture_failed")
                return LookResult(Status.CAPTURE_FAILED, self.look_id, 0, str(e))
            if T_base_flange is not None and self.description is not None:
                model = self.description.camera(self.cfg.camera)
                if model.mount == "tool":
                    frame = Frame(frame.camera, frame.rgb, frame.depth_m, frame.intrinsics,
                                  np.asarray(T_base_flange, float) @ model.T_mount_camera, frame.stamp_s, frame.meta)
            capture_ms = 1e3 * (time.perf_counter() - t0)
            return self._perceive(frame, capture_ms, with_robot=True)

    def _on_frame_event(self, event: RunEvent) -> None:
        self.counts["stale_frames"] += 1
        self.frame_events.append(event)

    def detect(self, frame: Frame) -> LookResult:
        """Perceive an uploaded frame: it becomes the current look (NEXT hands out its candidates; without a
        cell their poses are not checked for reachability)."""
        with self.lock:
            self.look_id += 1
            self.counts["detects"] += 1
            self.handed = None
            return self._perceive(frame, 0.0, with_robot=False)

    def _perceive(self, frame: Frame, capture_ms: float, with_robot: bool) -> LookResult:
        self.avoid.age()
        ctx = StageContext(None, self.avoid)
        t0 = time.perf_counter()
        try:
            found = []
            for c in self.perceive.perceive([frame], ctx):
                found.append(c)
                if len(found) >= self.cfg.max_candidates:
                    break
        except Exception as e:  # a frame perception cannot take (odd size, no depth): reported, not fatal
            log.warning("look %d: perception failed: %s", self.look_id, e)
            found = []
            perception_error = f"perception failed: {type(e).__name__}: {e}"
        else:
            perception_error = ""
        perception_ms = 1e3 * (time.perf_counter() - t0)
        # Spots the robot reported failed come last (policy "last") or not at all ("drop").
        perceived = [candidate_record(c, frame, with_base=True) for c in found]
        fresh = [i for i, c in enumerate(found) if not self.avoid.near(c.point_base_m)]
        held = [i for i in range(len(found)) if i not in fresh]
        order = fresh + (held if self.cfg.avoid.policy == "last" else [])
        ordered = [found[i] for i in order]
        self.frame, self.candidates, self.cursor = frame, ordered, 0
        self._plan_cell = self.cell if with_robot else None
        self.records = [perceived[i] for i in order]
        if ordered:
            status, message = Status.OBJECT_FOUND, f"{len(ordered)} candidate(s)"
        elif self.empty is not None and frame.depth_m is not None:
            empty, why = self.empty(frame)
            status, message = (Status.BIN_EMPTY if empty else Status.NO_OBJECTS), why
        else:
            status, message = Status.NO_OBJECTS, perception_error or "no candidate"
        self.last_status = status
        robot_pose = None
        if with_robot and self.cell is not None:
            try:
                robot_pose = np.round(self.cell.tool_pose(), 6).tolist()
            except CellError:
                robot_pose = None
        self.look_doc = {"look_id": self.look_id, "recipe": self.recipe, "models": self.models, "camera": frame.camera,
                         "stamp_s": frame.stamp_s, "t_unix": time.time(), "T_base_tool": robot_pose,
                         "status": status.name.lower(), "message": message,
                         "timings_ms": {"capture": round(capture_ms, 3), "perception": round(perception_ms, 3)},
                         "candidates": perceived, "order": order,
                         "max_candidates": self.cfg.max_candidates, "picks": []}
        snapshot = None
        if self.snapshots is not None and self.description is not None:
            snapshot = str(self.snapshots.save(self.look_id, frame, self.description, self.look_doc))
        self.look_doc["snapshot"] = snapshot
        self._timings = (capture_ms, perception_ms, snapshot)
        # one row per look; the look's first pick handed out fills it in, later picks of the look add rows
        self._look_row = None if self.db is None else self.db.add(
            self.look_id, self.recipe, status.name.lower(), None, capture_ms, perception_ms, None, snapshot)
        return LookResult(status, self.look_id, len(ordered), message, capture_ms, perception_ms)

    def _record_empty_look(self, status: str) -> None:
        self.last_status = Status.CAPTURE_FAILED
        self.candidates, self.records, self.cursor, self._look_row = [], [], 0, None  # nothing of an old look
        if self.db is not None:
            self.db.add(self.look_id, self.recipe, status)

    # ----------------------------------------------------------------- picks
    def next(self) -> tuple[Status, PickHandout | None, str]:
        """The next candidate of the current look with a reachable pick, or why there is none."""
        with self.lock:
            if self.frame is None:
                return Status.NOT_READY, None, "no look yet: send LOOK first"
            while self.cursor < len(self.candidates):
                i = self.cursor
                self.cursor += 1
                c = self.candidates[i]
                t0 = time.perf_counter()
                poses = _pose_for(c, self._plan_cell, self.cfg)
                plan_ms = 1e3 * (time.perf_counter() - t0)
                if poses is None:
                    continue
                record = {**self.records[i], "index": i}
                row = None
                if self.db is not None and self._look_row is not None:
                    row, self._look_row = self._look_row, None
                    self.db.set_candidate(row, record, plan_ms)
                elif self.db is not None:
                    cap, per, snap = self._timings
                    row = self.db.add(self.look_id, self.recipe, "object_found", record, cap, per, plan_ms, snap)
                self.handed = PickHandout(self.look_id, i, c, poses[0], poses[1], record, row)
                return Status.OBJECT_FOUND, self.handed, ""
            if self.last_status == Status.BIN_EMPTY:
                return Status.BIN_EMPTY, None, "the bin matches its empty reference"
            return Status.NO_OBJECTS, None, "no more candidates in this look: LOOK again"

    def result(self, ok: bool, reason: str = "") -> tuple[Status, str]:
        """The robot's report on the pick handed out last."""
        with self.lock:
            h = self.handed
            if h is None:
                return Status.NOT_READY, "no pick handed out: send NEXT first"
            self.handed = None
            reason = reason or ("picked" if ok else "failed")
            self.counts["picked" if ok else "failed"] += 1
            if not ok:
                self.avoid.add(h.candidate.point_base_m, reason)
            if self.db is not None and h.row_id is not None:
                self.db.set_outcome(h.row_id, ok, reason)
            if self.look_doc is not None and self.look_doc["look_id"] == h.look_id:
                self.look_doc["picks"].append({"index": h.index, "outcome": "ok" if ok else "fail", "reason": reason})
                if self.snapshots is not None:
                    self.snapshots.update(h.look_id, self.look_doc)
            return Status.OK, reason

    # ----------------------------------------------------------------- state
    def status(self) -> dict:
        with self.lock:
            n = self.counts["picked"] + self.counts["failed"]
            return {"recipe": self.recipe, "look_id": self.look_id,
                    "last_status": None if self.last_status is None else self.last_status.name.lower(),
                    "candidates": len(self.candidates), "remaining": max(0, len(self.candidates) - self.cursor),
                    "avoided_spots": len(self.avoid.spots), **self.counts,
                    "success_rate": self.counts["picked"] / n if n else None,
                    "camera": self.cfg.camera, "has_cell": self.cell is not None,
                    "uptime_s": round(time.time() - self.started_unix, 1)}

    def statistics(self) -> dict:
        if self.db is not None:
            return {**self.db.statistics(), "recipe": self.recipe}
        return self.status()

    def history(self) -> list[dict]:
        return self.db.history(self.cfg.history) if self.db is not None else []

    def overlay_rgb(self) -> np.ndarray | None:
        """The last frame with its candidates drawn, or None before the first look."""
        with self.lock:
            if self.frame is None:
                return None
            return overlay(self.frame, self.candidates, self.records)
