"""Observers that score a recipe's attempts from the simulator's ground truth, after the fact.

They watch a pipeline run (:class:`binpick.pipeline.observer.Observer`) and add scores to its records:
which part an attempt was at, how far a recipe's estimate was from the truth. They never change what
the run does.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from binpick.cell.sim.cell import SimCell
from binpick.collect.pose_staging import grasp_point_part
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.bin_roi import crop_padded
from binpick.perception.pick_points import (
    CropGeometry,
    PickPointConfig,
    region_pick_point,
)
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.observer import Observer
from binpick.pipeline.record import AttemptRecord

__all__ = ["part_centres", "top_face_centres", "nearest_part_xy", "nearest_part_3d", "PartScorer",
           "TwoLevelScorer", "UNetScorer", "PoseScorer", "ClassScorer"]


def part_centres(cell: SimCell) -> dict[int, np.ndarray]:
    """Centre (xy of the bounding box, base frame, metres) of every part in the bin."""
    out = {}
    for p in cell.part_states():
        if p.status == "in_bin":
            pts = cell.part_surface_points(p.id)
            out[p.id] = (pts[:, :2].min(axis=0) + pts[:, :2].max(axis=0)) / 2
    return out


def top_face_centres(cell: SimCell) -> dict[int, np.ndarray]:
    """``(3,)`` centre of each in-bin part's top face (the origin seed 001's pose labels use), base frame."""
    out = {}
    for p in cell.part_states():
        if p.status == "in_bin":
            local = transform_points(invert_T(p.T_world_part), cell.part_surface_points(p.id))
            out[p.id] = transform_points(p.T_world_part, grasp_point_part(local)[None])[0]
    return out


def nearest_part_xy(centres: Mapping[int, np.ndarray], point: np.ndarray | None) -> tuple[int | None, float | None]:
    """The part whose centre is nearest ``point`` in xy and that distance in mm; (None, None) without one."""
    if point is None or not centres:
        return None, None
    pid = min(centres, key=lambda i: float(np.linalg.norm(centres[i][:2] - np.asarray(point)[:2])))
    return pid, float(np.linalg.norm(centres[pid][:2] - np.asarray(point)[:2])) * 1000


def nearest_part_3d(centres: Mapping[int, np.ndarray], point: np.ndarray) -> int | None:
    """The part whose centre is nearest ``point`` in 3-D (stacked parts share their xy), or None."""
    return min(centres, key=lambda pid: float(np.linalg.norm(centres[pid] - point)), default=None)


class PartScorer(Observer):
    """Names the part each record ended at: the in-bin part (as the cycle started) nearest the final point,
    by bounding-box centre in xy (``xy``) or by 3-D centre (``3d``)."""

    def __init__(self, cell: SimCell, by: str = "xy") -> None:
        self.cell, self.by = cell, by
        self.names = {p.id: p.name for p in cell.part_states()}
        self.centres: dict[int, np.ndarray] = {}

    def on_cycle(self, cycle: int) -> None:
        self.centres = part_centres(self.cell) if self.by == "xy" else {
            p.id: p.T_world_part[:3, 3] for p in self.cell.part_states() if p.status == "in_bin"}

    def on_record(self, record: AttemptRecord) -> Mapping[str, object]:
        point = np.asarray(record.candidate["point_base_m"], float)
        pid = nearest_part_xy(self.centres, point)[0] if self.by == "xy" else nearest_part_3d(self.centres, point)
        return {"part_id": pid, "part_name": self.names.get(pid, "?") if pid else "?"}


class TwoLevelScorer(PartScorer):
    """Seed 000's first-level errors: the fix and the CFN's own answer, to the nearest part centre (mm)."""

    def on_select(self, candidate: Candidate) -> Mapping[str, object]:
        fix = candidate.extras.get("fix")
        if fix is None:
            return {}
        return {"first_level_error_mm": nearest_part_xy(self.centres, fix.point_base_m)[1],
                "cfn_error_mm": nearest_part_xy(self.centres, fix.cfn_answer_base_m)[1]}


class ClassScorer(PartScorer):
    """Whether the recognised class is the part's (by part name → class id), for recipes that classify."""

    def __init__(self, cell: SimCell, class_of_part: Mapping[str, int], by: str = "3d") -> None:
        super().__init__(cell, by)
        self.class_of_part = dict(class_of_part)
        self._selected: dict[str, object] = {}

    def on_select(self, candidate: Candidate) -> Mapping[str, object]:
        centre = {k: v for k, v in self.centres.items()}
        pid = nearest_part_3d(centre, candidate.point_base_m) if self.by == "3d" else \
            nearest_part_xy(centre, candidate.point_base_m)[0]
        name = self.names.get(pid, "") if pid else ""
        cid = candidate.extras.get("class_id")
        self._selected = {"part_id": pid, "part_name": name or "?",
                          "class_correct": (self.class_of_part.get(name) == cid) if pid and cid is not None else None}
        return self._selected

    def on_record(self, record: AttemptRecord) -> Mapping[str, object]:
        return self._selected


class UNetScorer(Observer):
    """Seed 002's scores at selection (nothing has moved since the capture): the true instance under the
    pick pixel, whether its class is the part's, and the pick point against the same rule applied to the
    true mask and the true depth (mm)."""

    def __init__(self, cell: SimCell, class_of_part: Mapping[str, int], points: PickPointConfig) -> None:
        self.cell, self.class_of_part, self.points = cell, dict(class_of_part), points
        self.names = {p.id: p.name for p in cell.part_states()}
        self._scene: dict | None = None

    def on_perceived(self, perception) -> None:
        self._scene = self.cell.render_truth("overhead")

    def on_select(self, candidate: Candidate) -> Mapping[str, object]:
        target, roi = candidate.extras.get("target"), candidate.extras.get("roi")
        if target is None or roi is None or self._scene is None:
            return {}
        gt_ids = crop_padded(self._scene["instances"], roi)
        u, v = (round(float(c)) for c in roi.to_crop(np.asarray(target.centre_px)))
        pid = int(gt_ids[v, u]) if 0 <= v < gt_ids.shape[0] and 0 <= u < gt_ids.shape[1] else 0
        name = self.names.get(pid, "?") if pid else "?"
        err = None
        if pid:
            scene = CropGeometry.of(self._scene["depth_m"], candidate.extras["frame_intrinsics"],
                                    candidate.extras["T_base_camera"], roi, self.points)
            truth = region_pick_point(gt_ids == pid, scene, self.points)
            err = None if truth is None else float(np.linalg.norm(truth[1] - target.point_base_m)) * 1000
        return {"part_id": pid or None, "part_name": name,
                "class_correct": (self.class_of_part.get(name) == target.class_id) if pid else None,
                "pick_point_error_mm": err}


class PoseScorer(Observer):
    """Seed 001's scores: the part the attempt ended at (nearest top-face centre in 3-D, as the cycle
    started) and its true tilt."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell
        self.names = {p.id: p.name for p in cell.part_states()}
        self.centres: dict[int, np.ndarray] = {}
        self.tilts: dict[int, float] = {}

    def on_cycle(self, cycle: int) -> None:
        self.centres = top_face_centres(self.cell)
        self.tilts = {p.id: float(np.degrees(np.arccos(np.clip(p.T_world_part[2, 2], -1.0, 1.0))))
                      for p in self.cell.part_states() if p.status == "in_bin"}

    def on_record(self, record: AttemptRecord) -> Mapping[str, object]:
        pid = nearest_part_3d(self.centres, np.asarray(record.candidate["point_base_m"], float))
        out: dict[str, object] = {"part_id": pid, "part_name": self.names.get(pid, "?") if pid else "?"}
        if pid is not None and pid in self.tilts:
            out["tilt_deg"] = self.tilts[pid]
        return out


def scorers_for(recipe: str, cell: SimCell, models: object, cfg: object) -> list[Observer]:
    """The observers that score a recipe's records in the cell (the part each ended at, and the recipe's own
    errors where its bench measures them)."""
    if recipe == "two-level":
        return [TwoLevelScorer(cell)]
    if recipe in ("unet-watershed", "watershed-stereo"):
        return [UNetScorer(cell, models.class_of_part, cfg.points), PartScorer(cell)]  # type: ignore[attr-defined]
    if recipe == "pose-hierarchy":
        return [PoseScorer(cell)]
    if recipe == "selfsup-grasp":
        return [ClassScorer(cell, models.class_of_part)]  # type: ignore[attr-defined]
    if recipe == "binpick" and getattr(models, "unet", None) is not None:  # learned mode sorts by class
        return [ClassScorer(cell, models.unet.class_of_part)]  # type: ignore[attr-defined]
    return [PartScorer(cell)]
