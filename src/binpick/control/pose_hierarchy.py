"""Seed 001's controller (chapter 5, Algorithms 1–5): select, pick and align with one eye-in-hand camera.

A hierarchy of three behaviours, each lower one more fine-grained:

* **Selection** (Alg 1–3). :meth:`PoseHierarchyController.find_object` scans the
  bin with the ``wrist_center`` camera (the ring-lit one, the thesis's LED camera)
  from one view over the bin's centre, or from two views over its halves when one
  does not cover the bin's floor (:func:`scan_views`); every detection's pose is
  estimated, those the occlusion classifier says lie under a close neighbour
  (eq 4.21 pairs) are dropped (:func:`unoccluded`), and the highest estimate is
  selected. :meth:`~PoseHierarchyController.prepare_for_pick` moves the camera
  straight down 0.6 m above it (lower, in steps, where the arm cannot reach that
  high; the point clamped into the bin first).
* **Picking** (Alg 4). :meth:`~PoseHierarchyController.try_to_pick`: up to 3
  picking attempts; each starts from the view above the part's latest estimate,
  aligns (at most 10 iterations), then grasps with the shared suction pick
  (:mod:`binpick.control.suction_pick`: approach along the estimated normal,
  vacuum check, lift, place over the tray).
* **Aligning** (Alg 5). :meth:`~PoseHierarchyController.align_gripper`: one
  capture, re-detection of the tracked part (in image space, :func:`track_detection`;
  when the closer view shows a neighbour lying on it, :func:`lying_on`, that
  neighbour is tracked instead) and re-estimation, averaged over the loop's last few estimates
  (:func:`fuse_estimates`; the thesis uses the latest alone); aligned when the
  camera already is where the estimate asks for (:func:`alignment_error` within
  the tolerances), else the camera moves to the pose whose optical axis is the
  estimated normal reversed, ``δ`` from the estimated origin
  (:func:`alignment_pose`).

Alg 4 as printed returns after the first aligning loop whatever happened; the
text says a failed pick repeats the approach twice more. Here every picking
attempt that fails — no seal, a drop, or no alignment within the iteration
limit — uses one of the 3, so estimates that never converge end the cycle after
3 × 10 iterations as ``unreachable`` (§5.1: "after it reaches the iteration
limit, it signalizes that the object is unreachable").

Software limits (§5): every camera pose is turned into a tool pose through the
hand-eye transform and checked with ``cell.reachable_tool_pose`` (reach and the
workspace's low zones: the tool never goes below the bin's rim outside the
bin's interior shrunk by the cup), and every straight move's path with
``cell.workspace.violation`` (lifting to the transit height first where the
straight path would cross a wall). Parts whose estimated normal points down
(§5.1: "flipped upside-down … not considered") are reported and left, and the
spot is not selected again for a while, nor are spots found unreachable.

Frames and units: base frame, metres, radians inside (degrees only in config
fields named ``_deg``); camera frames OpenCV (x right, y down, z forward).
Perception comes in as three callables (:data:`Detect`, :data:`Estimate`,
:data:`Occlusion`) so tests can drive the controller with ground truth.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Cell, Frame
from binpick.cell.workspace import Box, segment_points
from binpick.control.pose_steps import (
    R_LOOK_DOWN,
    Detect,
    Estimate,
    Occlusion,
    alignment_error,
    alignment_pose,
    fuse_estimates,
    is_upside_down,
    lying_on,
    merge_views,
    scan_views,
    select_highest,
    track_detection,
    unoccluded,
)
from binpick.control.suction_pick import (
    PickOutcome,
    SuctionPickConfig,
    execute_suction_pick,
    lift_to_transit,
    plan_suction_pick,
)
from binpick.control.two_level import run_cycles
from binpick.errors import CellError, ConfigError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import (
    invert_T,
    make_T,
    rotation_about_axis,
)
from binpick.perception.pose_estimate import PoseEstimate

__all__ = [
    "Detect", "Estimate", "Occlusion", "PoseHierarchyConfig", "Selection", "Alignment", "PoseCycleResult",
    "PoseHierarchyController", "unoccluded", "select_highest", "merge_views", "scan_views", "alignment_pose",
    "alignment_error", "track_detection", "lying_on", "fuse_estimates", "is_upside_down", "R_LOOK_DOWN",
]

@dataclass(frozen=True)
class PoseHierarchyConfig:
    """Limits and settings of the controller (thesis chapter 5; lengths m, angles deg, times s).

    Attributes:
        camera: the eye-in-hand camera (thesis: the gripper camera with its LEDs).
        scan_height_m: camera height above the bin floor at the selection scan.
        scan_margin_px: the bin floor's corners must project this far inside the image for one view
            to cover the bin; else two views over its halves (Alg 1–3 text: "two images from two
            different locations").
        above_m: Alg 3: the camera this far above the selected part's estimate.
        min_above_m, above_step_m: where the arm cannot reach ``above_m``, lower in these steps, down
            to ``min_above_m`` (the pose CNNs saw the part from 0.25–0.6 m).
        delta_m: Alg 5's δ: the aligned camera's distance from the estimated origin along the normal.
        max_pick_attempts: Alg 4's picking loop (3).
        max_align_iterations: Alg 4's aligning loop (10).
        align_tol_m: aligned when the point ``δ`` ahead on the optical axis is this close to the
            estimated origin …
        align_tol_deg: … and the optical axis this close to the reversed estimated normal (the grip
            tolerance is ±6 mm, ±7°, §3).
        track_box_fraction: while aligning, the part is the detection whose box centre is nearest the
            previous estimate's projection into the new image, if closer than this share of the box's
            side; else it is lost (image space: a depth error moves an estimate's base xy, not its
            pixel).
        first_track_box_fraction: the same at an attempt's first iteration, whose view is above the
            selection scan's estimate: from 0.6 m that estimate can be 5 cm off (it is the coarse
            one), so the part may sit well off the image centre; the nearest detection is it.
        fuse_last: the aligning loop's estimate is the mean of the tracked part's last this many
            estimates (weighted by 1 / depth², :func:`fuse_estimates`): the part does not move
            while the camera aligns, and one CNN estimate's error (3° on average, 15° at worst) would
            otherwise make the camera hunt around the tolerance. 1 = the thesis (the latest only).
        same_part_radius_m: estimates from the two scan views this close (xy) are one part.
        close_factor: eq 4.21's 1.4.
        upside_down_max_z: an estimated normal with base z at or below this is upside down (§5.1).
        remember_cycles, remember_radius_m: a spot found upside down or unreachable, or lost in the
            last attempt, is not selected again for this many cycles, within this radius (xy); a part
            whose grasps failed may be selected again at once (it has often moved into a steadier
            pose, §6.3).
        roll_step_deg: camera roll about its optical axis tried in these steps when a pose is
            out of reach (the camera sits off the tool axis, so the roll moves the arm).
        move_speed_m_s, settle_s: camera moves, and the wait before each capture.
        pick: the shared suction pick (overtravel: the depth is known to a few mm only).
    """

    camera: str = "wrist_center"
    scan_height_m: float = 0.6
    scan_margin_px: int = 8
    above_m: float = 0.6
    min_above_m: float = 0.3
    above_step_m: float = 0.05
    delta_m: float = 0.3
    max_pick_attempts: int = 3
    max_align_iterations: int = 10
    align_tol_m: float = 0.005
    align_tol_deg: float = 5.0
    track_box_fraction: float = 0.5
    first_track_box_fraction: float = 2.0
    fuse_last: int = 3
    same_part_radius_m: float = 0.04
    close_factor: float = 1.4
    upside_down_max_z: float = 0.0
    remember_cycles: int = 20
    remember_radius_m: float = 0.04
    roll_step_deg: float = 30.0
    move_speed_m_s: float = 0.6
    settle_s: float = 0.15
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.02))

    def __post_init__(self) -> None:
        for name in ("max_pick_attempts", "max_align_iterations", "remember_cycles", "fuse_last"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"PoseHierarchyConfig.{name} must be a positive integer, got {v!r}")
        checks = [
            (0 < self.min_above_m <= self.above_m, "min_above_m must be in (0, above_m]"),
            (self.above_step_m > 0, "above_step_m must be positive (e.g. 0.05)"),
            (self.delta_m > 0 and self.scan_height_m > 0, "delta_m and scan_height_m must be positive"),
            (self.align_tol_m > 0 and self.align_tol_deg > 0, "align_tol_m and align_tol_deg must be positive"),
            (min(self.track_box_fraction, self.first_track_box_fraction, self.same_part_radius_m,
                 self.remember_radius_m) > 0,
             "track_box_fraction, first_track_box_fraction, same_part_radius_m and remember_radius_m must be "
             "positive"),
            (self.close_factor > 0, "close_factor must be positive (eq 4.21: 1.4)"),
            (-1.0 <= self.upside_down_max_z < 1.0, "upside_down_max_z must be in [-1, 1) (0: pointing below the "
                                                   "horizon)"),
            (0 < self.roll_step_deg <= 180, "roll_step_deg must be in (0, 180]"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ConfigError(f"PoseHierarchyConfig: {msg}")


@dataclass(frozen=True, eq=False)
class Selection:
    """What FindObject (Alg 2) chose: the highest unoccluded estimate, and what the scan saw."""

    estimate: PoseEstimate
    views: int  # scan views taken
    detections: int  # detections over all views (a part seen twice counts twice)
    occluded: int  # of those, dropped as lying under a close neighbour


@dataclass(frozen=True, eq=False)
class Alignment:
    """How an aligning loop ended: the latest estimate, iterations used, whether aligned, and why not."""

    estimate: PoseEstimate
    iterations: int
    aligned: bool
    reason: str = ""


@dataclass(frozen=True, eq=False)
class PoseCycleResult:
    """One SelectAndPick iteration: the record a recipe report keeps per attempt.

    ``found``: FindObject selected a part; ``attempted``: TryToPick ran for it (an upside-down part is
    found, reported and not attempted); ``aligning_iterations``: one entry per picking attempt.
    """

    found: bool
    attempted: bool
    success: bool
    reason: str
    pick_attempts: int  # suction picks tried (aligned attempts)
    aligning_iterations: tuple[int, ...]
    selection: Selection | None
    estimate: PoseEstimate | None  # the part's latest estimate
    selection_s: float  # wall time of the scan and the selection


def _roll_order(step_deg: float) -> list[float]:
    """0, +s, −s, +2s, −2s, … up to ±180°, radians."""
    k = int(np.floor(180.0 / step_deg + 1e-9))
    out = [0.0]
    for i in range(1, k + 1):
        out += [i * step_deg, -i * step_deg]
    return [float(np.radians(a)) for a in dict.fromkeys(round(a, 9) for a in out if -180.0 < a <= 180.0)]


# ----------------------------------------------------------------------------- the controller


class PoseHierarchyController:
    """Algorithms 1–5 through a :class:`~binpick.cell.interface.Cell` and three perception callables.

    Args:
        cell: the cell (only its interface is used).
        detect, estimate, occlusion: perception (module docstring; the recipe wraps the HOG
            detector and the three CNNs, tests pass ground truth).
        cfg: limits and settings.
        T_tool_camera: ``(4, 4)`` hand-eye transform of ``cfg.camera``; None: measured once from a
            capture and the tool pose.
        on_select: called with each :class:`Selection` before anything moves towards it (a bench
            scores the choice against the ground truth there).
    """

    def __init__(self, cell: Cell, detect: Detect, estimate: Estimate, occlusion: Occlusion,
                 cfg: PoseHierarchyConfig, T_tool_camera: np.ndarray | None = None,
                 on_select: Callable[[Selection], None] | None = None) -> None:
        self.cell, self.detect, self.estimate, self.occlusion, self.cfg = cell, detect, estimate, occlusion, cfg
        self.on_select = on_select
        self._T_tool_camera = None if T_tool_camera is None else np.asarray(T_tool_camera, float)
        self._intrinsics: CameraIntrinsics | None = None
        self._remembered: list[tuple[np.ndarray, int]] = []  # (xy, cycles left)

    # ----------------------------------------------------------- Alg 1
    def select_and_pick(self, max_attempts: int = 200, max_idle_cycles: int = 5,
                        on_cycle: Callable[[PoseCycleResult], None] | None = None,
                        stop: Callable[[], bool] = lambda: False) -> list[PoseCycleResult]:
        """Alg 1: cycle until FindObject finds nothing, ``stop()``, ``max_attempts`` attempts, or
        ``max_idle_cycles`` cycles in a row without a pick; the arm goes home at the end."""
        found = [True]

        def done() -> bool:
            return stop() or not found[0]

        def seen(r: PoseCycleResult) -> None:
            found[0] = r.found
            if on_cycle:
                on_cycle(r)

        return run_cycles(self, done, max_attempts, max_idle_cycles, seen)  # type: ignore[arg-type]

    def cycle(self) -> PoseCycleResult:
        """One iteration of Alg 1: find, report upside-down parts, prepare, try to pick."""
        self._remembered = [(xy, n - 1) for xy, n in self._remembered if n > 1]
        t0 = time.perf_counter()
        selection = self.find_object()
        t_sel = time.perf_counter() - t0
        if selection is None:
            return PoseCycleResult(False, False, False, "not_found: no unoccluded part detected in the bin", 0, (),
                                   None, None, t_sel)
        if self.on_select:
            self.on_select(selection)
        est = selection.estimate
        if is_upside_down(est, self.cfg.upside_down_max_z):
            self._remember(est)
            x, y, _ = est.p_base_m
            return PoseCycleResult(True, False, False,
                                   f"upside_down: the part at ({x:.3f}, {y:.3f}) m lies upside down (estimated normal "
                                   f"z {est.normal_base[2]:+.2f}); left in the bin, remove it by hand", 0, (),
                                   selection, est, t_sel)
        return self.try_to_pick(selection, t_sel)

    # ----------------------------------------------------------- Alg 2
    def find_object(self) -> Selection | None:
        """Alg 2: scan the bin, detect, estimate, drop the occluded and the remembered spots, take the highest."""
        views = scan_views(self._bin_box(), self._camera_intrinsics(), self.cfg.scan_height_m, self.cfg.scan_margin_px)
        seen: list[tuple[list[PoseEstimate], list[PoseEstimate]]] = []
        detections = occluded = 0
        for T_cam in views:
            if not self.move_camera([T_cam, *self._lower(T_cam)]):
                continue
            kept, occ = self.perceive(self._capture())
            seen.append((kept, occ))
            detections += len(kept) + len(occ)
            occluded += len(occ)
        candidates = [e for e in merge_views(seen, self.cfg.same_part_radius_m) if not self._is_remembered(e)]
        best = select_highest(candidates)
        return None if best is None else Selection(best, len(seen), detections, occluded)

    def perceive(self, frame: Frame) -> tuple[list[PoseEstimate], list[PoseEstimate]]:
        """Detect and estimate every part of one frame: ``(unoccluded estimates, occluded estimates)``."""
        boxes = np.asarray(self.detect(frame), np.float64).reshape(-1, 4)
        if not len(boxes):
            return [], []
        keep = unoccluded(frame, boxes, self.occlusion, self.cfg.close_factor)
        estimates = self.estimate(frame, boxes)
        if len(estimates) != len(boxes):
            raise ValueError(f"the pose estimator returned {len(estimates)} poses for {len(boxes)} boxes; it must "
                             "return one per box (None where it has none)")
        kept = [e for e, k in zip(estimates, keep) if k and e is not None]
        return kept, [e for e, k in zip(estimates, keep) if not k and e is not None]

    # ----------------------------------------------------------- Alg 3
    def prepare_for_pick(self, estimate: PoseEstimate) -> bool:
        """Alg 3: the camera straight down ``above_m`` over the estimate (clamped into the bin; lower
        where out of reach); False when no such view is reachable."""
        box = self._bin_box()
        xy = np.clip(np.asarray(estimate.p_base_m[:2], float), np.asarray(box.lo[:2]), np.asarray(box.hi[:2]))
        T = make_T(R_LOOK_DOWN, np.r_[xy, float(estimate.p_base_m[2]) + self.cfg.above_m])
        return self.move_camera([T, *self._lower(T)])

    # ----------------------------------------------------------- Alg 4
    def try_to_pick(self, selection: Selection, selection_s: float = 0.0) -> PoseCycleResult:
        """Alg 4: up to ``max_pick_attempts`` attempts, each from the view above the latest estimate:
        align (at most ``max_align_iterations``), then pick."""
        cfg = self.cfg
        est = selection.estimate
        iterations: list[int] = []
        picks, reason = 0, ""
        for _attempt in range(cfg.max_pick_attempts):
            if not self.prepare_for_pick(est):
                iterations.append(0)
                reason = "unreachable: no reachable camera pose above the part"
                continue
            alignment = self.align(est)
            est = alignment.estimate
            iterations.append(alignment.iterations)
            if not alignment.aligned:
                reason = alignment.reason
                continue
            picks += 1
            outcome = self.pick(est)
            if outcome.success:
                return PoseCycleResult(True, True, True, outcome.reason, picks, tuple(iterations), selection, est,
                                       selection_s)
            reason = outcome.reason
        if reason.startswith(("unreachable", "lost")):
            # §5.1: signalled and left; a spot lost from every view above it was most likely a false
            # detection. A failed grasp may work next cycle instead (the part has often moved).
            self._remember(est)
        self._retract()
        return PoseCycleResult(True, True, False, reason, picks, tuple(iterations), selection, est, selection_s)

    def align(self, estimate: PoseEstimate) -> Alignment:
        """Alg 4's aligning loop: :meth:`align_gripper` until aligned or ``max_align_iterations``."""
        est, history = estimate, []
        for j in range(1, self.cfg.max_align_iterations + 1):
            new, aligned = self.align_gripper(est, history)
            if new is None:
                return Alignment(est, j, False, "lost: the part is no longer detected near its last estimate")
            est = new
            if aligned:
                return Alignment(est, j, True)
        return Alignment(est, self.cfg.max_align_iterations, False,
                         f"unreachable: not aligned within {self.cfg.max_align_iterations} iterations")

    # ----------------------------------------------------------- Alg 5
    def align_gripper(self, estimate: PoseEstimate, history: list[PoseEstimate] | None = None
                      ) -> tuple[PoseEstimate | None, bool]:
        """Alg 5, one iteration: capture, find the tracked part again (:func:`track_detection`), estimate
        its pose (fused with the loop's earlier ones, :func:`fuse_estimates`); aligned when the camera
        already is where that estimate asks for, else move there.

        Args:
            estimate: the part's latest estimate.
            history: the loop's earlier estimates of it; this iteration's is appended.

        Returns:
            ``(new estimate or None when the part is lost, aligned)``.
        """
        history = [] if history is None else history
        frame = self._capture()
        boxes = np.asarray(self.detect(frame), np.float64).reshape(-1, 4)
        estimates = self.estimate(frame, boxes) if len(boxes) else []
        gate = self.cfg.first_track_box_fraction if not history else self.cfg.track_box_fraction
        i = track_detection(frame, estimates, estimate, gate)
        if i is None:
            return None, False
        top = lying_on(frame, boxes, i, self.occlusion, self.cfg.close_factor)
        if top is not None and estimates[top] is not None:
            # The closer view shows a neighbour lying on the tracked part (the scan's classifier missed
            # it): that neighbour is the one to pick; the earlier estimates were of another part.
            i = top
            history.clear()
        history.append(estimates[i])
        est = fuse_estimates(history[-self.cfg.fuse_last:], frame.T_base_camera)
        err_m, err_deg = alignment_error(frame.T_base_camera, est, self.cfg.delta_m)
        if err_m <= self.cfg.align_tol_m and err_deg <= self.cfg.align_tol_deg:
            return est, True
        self.move_camera([alignment_pose(est, self.cfg.delta_m, frame.T_base_camera[:3, 0])])
        return est, False

    def pick(self, estimate: PoseEstimate) -> PickOutcome:
        """Grasp at the estimated origin along the estimated normal: approach, vacuum check, lift, place."""
        plan = plan_suction_pick(self.cell, estimate.p_base_m, estimate.normal_base, self.cfg.pick)
        if plan is None:
            return PickOutcome(False, "no_reachable_pose: no collision-free approach to the estimate", 0.0)
        return execute_suction_pick(self.cell, plan, self.cfg.pick)

    # ----------------------------------------------------------- motion
    def move_camera(self, poses: list[np.ndarray]) -> bool:
        """Move the camera to the first of ``poses`` (``T_base_camera``) that the arm reaches, each tried
        at rolls about its optical axis; the path checked against the workspace (lifting to the transit
        height first where the straight path would cross a wall). False when none is reachable."""
        T_tc = self._hand_eye()
        for T_cam in poses:
            for roll in _roll_order(self.cfg.roll_step_deg):
                T_r = T_cam.copy()
                T_r[:3, :3] = T_cam[:3, :3] @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), roll)
                T_tool = self.cell.reachable_tool_pose(T_r @ invert_T(T_tc), yaw_search=False)
                if T_tool is not None and self._move_tool(T_tool):
                    self.cell.wait(self.cfg.settle_s)
                    return True
        return False

    def _move_tool(self, T_tool: np.ndarray) -> bool:
        try:
            if self._path_blocked(T_tool):
                lift_to_transit(self.cell, self.cfg.pick)
                if self._path_blocked(T_tool):
                    return False
            self.cell.move_tool(T_tool, self.cfg.move_speed_m_s)
        except CellError:
            return False
        return True

    def _path_blocked(self, T_tool: np.ndarray) -> bool:
        path = segment_points(self.cell.tool_pose()[:3, 3], T_tool[:3, 3])
        return self.cell.workspace.violation(path) is not None

    def _lower(self, T_cam: np.ndarray) -> list[np.ndarray]:
        """``T_cam`` moved down in ``above_step_m`` steps, keeping at least ``min_above_m`` over the
        point it was ``above_m`` above (the clamp into the arm's reach)."""
        cfg = self.cfg
        steps = int(np.floor((cfg.above_m - cfg.min_above_m) / cfg.above_step_m + 1e-9))
        out = []
        for k in range(1, steps + 1):
            T = T_cam.copy()
            T[2, 3] -= k * cfg.above_step_m
            out.append(T)
        return out

    def _retract(self) -> None:
        """Up to the transit height, else home; the next cycle's moves start from wherever that left it."""
        for step in (lambda: lift_to_transit(self.cell, self.cfg.pick), self.cell.home):
            try:
                step()
                return
            except CellError:
                continue

    # ----------------------------------------------------------- state
    def _capture(self) -> Frame:
        frame = self.cell.capture(self.cfg.camera)
        self._intrinsics = frame.intrinsics
        return frame

    def _camera_intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            self._hand_eye()
        assert self._intrinsics is not None
        return self._intrinsics

    def _hand_eye(self) -> np.ndarray:
        """``T_tool_camera``: given, or measured once (a capture's camera pose against the tool pose)."""
        if self._T_tool_camera is None:
            frame = self._capture()
            self._T_tool_camera = invert_T(self.cell.tool_pose()) @ frame.T_base_camera
        return self._T_tool_camera

    def _bin_box(self) -> Box:
        box = next((b for name, b in self.cell.workspace.low_zones if name == "bin"), None)
        if box is None:
            raise ConfigError("the cell's workspace has no 'bin' zone: the controller needs the bin's interior "
                              "(WorkspaceLimits.low_zones entry named 'bin')")
        return box

    def _remember(self, estimate: PoseEstimate) -> None:
        self._remembered.append((np.asarray(estimate.p_base_m[:2], float).copy(), self.cfg.remember_cycles))

    def _is_remembered(self, estimate: PoseEstimate) -> bool:
        return any(np.linalg.norm(estimate.p_base_m[:2] - xy) < self.cfg.remember_radius_m
                   for xy, _ in self._remembered)
