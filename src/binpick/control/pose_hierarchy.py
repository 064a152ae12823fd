"""Seed 001's control (chapter 5, Algorithms 1–5): its settings and camera motion.

The recipe (:mod:`binpick.recipes.pose_hierarchy`) runs Algorithms 1–5 as stages
(:mod:`binpick.stages.pose_scan`, :mod:`binpick.stages.pose_align`) in the one pick
loop; a hierarchy of three behaviours, each lower one more fine-grained:

* **Selection** (Alg 1–3). :class:`~binpick.stages.pose_scan.PoseScan` scans the
  bin with the ``wrist_center`` camera (the ring-lit one, the thesis's LED camera)
  from one view over the bin's centre, or from two views over its halves when one
  does not cover the bin's floor (:func:`scan_views`); every detection's pose is
  estimated, those the occlusion classifier says lie under a close neighbour
  (eq 4.21 pairs) are dropped (:func:`unoccluded`), and the highest estimate is
  selected. :class:`~binpick.stages.pose_align.PoseAlign` first moves the camera
  straight down 0.6 m above it (lower, in steps, where the arm cannot reach that
  high; the point clamped into the bin first).
* **Picking** (Alg 4). Up to 3 picking attempts (the loop's
  ``tries_per_candidate``); each starts from the view above the part's latest estimate,
  aligns (at most 10 iterations), then grasps with the shared suction pick
  (:mod:`binpick.control.suction_pick`: approach along the estimated normal,
  vacuum check, lift, place over the tray).
* **Aligning** (Alg 5). :meth:`~binpick.stages.pose_align.PoseAlign.align_gripper`: one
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
Perception comes in as three callables (:data:`~binpick.control.pose_steps.Detect`,
``Estimate``, ``Occlusion``) so tests can drive the stages with ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Cell
from binpick.cell.workspace import Box, segment_points
from binpick.control.suction_pick import SuctionPickConfig, lift_to_transit
from binpick.errors import CellError, ConfigError
from binpick.geometry.transforms import invert_T, rotation_about_axis
from binpick.perception.pose_estimate import PoseEstimate

__all__ = ["PoseHierarchyConfig", "Alignment", "move_camera", "lowered_views", "retract", "bin_box"]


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
    max_align_iterations: int = 10
    align_tol_m: float = 0.005
    align_tol_deg: float = 5.0
    track_box_fraction: float = 0.5
    first_track_box_fraction: float = 2.0
    fuse_last: int = 3
    same_part_radius_m: float = 0.04
    close_factor: float = 1.4
    upside_down_max_z: float = 0.0
    roll_step_deg: float = 30.0
    move_speed_m_s: float = 0.6
    settle_s: float = 0.15
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.02))

    def __post_init__(self) -> None:
        for name in ("max_align_iterations", "fuse_last"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"PoseHierarchyConfig.{name} must be a positive integer, got {v!r}")
        checks = [
            (0 < self.min_above_m <= self.above_m, "min_above_m must be in (0, above_m]"),
            (self.above_step_m > 0, "above_step_m must be positive (e.g. 0.05)"),
            (self.delta_m > 0 and self.scan_height_m > 0, "delta_m and scan_height_m must be positive"),
            (self.align_tol_m > 0 and self.align_tol_deg > 0, "align_tol_m and align_tol_deg must be positive"),
            (min(self.track_box_fraction, self.first_track_box_fraction, self.same_part_radius_m) > 0,
             "track_box_fraction, first_track_box_fraction and same_part_radius_m must be positive"),
            (self.close_factor > 0, "close_factor must be positive (eq 4.21: 1.4)"),
            (-1.0 <= self.upside_down_max_z < 1.0, "upside_down_max_z must be in [-1, 1) (0: pointing below the "
                                                   "horizon)"),
            (0 < self.roll_step_deg <= 180, "roll_step_deg must be in (0, 180]"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ConfigError(f"PoseHierarchyConfig: {msg}")


@dataclass(frozen=True, eq=False)
class Alignment:
    """How an aligning loop ended: the latest estimate, iterations used, whether aligned, and why not."""

    estimate: PoseEstimate
    iterations: int
    aligned: bool
    reason: str = ""


def _roll_order(step_deg: float) -> list[float]:
    """0, +s, −s, +2s, −2s, … up to ±180°, radians."""
    k = int(np.floor(180.0 / step_deg + 1e-9))
    out = [0.0]
    for i in range(1, k + 1):
        out += [i * step_deg, -i * step_deg]
    return [float(np.radians(a)) for a in dict.fromkeys(round(a, 9) for a in out if -180.0 < a <= 180.0)]


# ----------------------------------------------------------------------------- camera motion


def move_camera(cell: Cell, poses: list[np.ndarray], T_tool_camera: np.ndarray, cfg: PoseHierarchyConfig) -> bool:
    """Move the camera to the first of ``poses`` (``T_base_camera``) that the arm reaches, each tried at
    rolls about its optical axis; the path checked against the workspace (lifting to the transit height
    first where the straight path would cross a wall). False when none is reachable."""
    for T_cam in poses:
        for roll in _roll_order(cfg.roll_step_deg):
            T_r = T_cam.copy()
            T_r[:3, :3] = T_cam[:3, :3] @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), roll)
            T_tool = cell.reachable_tool_pose(T_r @ invert_T(T_tool_camera), yaw_search=False)
            if T_tool is not None and _move_tool(cell, T_tool, cfg):
                cell.wait(cfg.settle_s)
                return True
    return False


def _move_tool(cell: Cell, T_tool: np.ndarray, cfg: PoseHierarchyConfig) -> bool:
    try:
        if _path_blocked(cell, T_tool):
            lift_to_transit(cell, cfg.pick)
            if _path_blocked(cell, T_tool):
                return False
        cell.move_tool(T_tool, cfg.move_speed_m_s)
    except CellError:
        return False
    return True


def _path_blocked(cell: Cell, T_tool: np.ndarray) -> bool:
    return cell.workspace.violation(segment_points(cell.tool_pose()[:3, 3], T_tool[:3, 3])) is not None


def lowered_views(T_cam: np.ndarray, cfg: PoseHierarchyConfig) -> list[np.ndarray]:
    """``T_cam`` moved down in ``above_step_m`` steps, keeping at least ``min_above_m`` over the point it
    was ``above_m`` above (the clamp into the arm's reach)."""
    steps = int(np.floor((cfg.above_m - cfg.min_above_m) / cfg.above_step_m + 1e-9))
    out = []
    for k in range(1, steps + 1):
        T = T_cam.copy()
        T[2, 3] -= k * cfg.above_step_m
        out.append(T)
    return out


def retract(cell: Cell, cfg: PoseHierarchyConfig) -> None:
    """Up to the transit height, else home; the next moves start from wherever that left it."""
    for step in (lambda: lift_to_transit(cell, cfg.pick), cell.home):
        try:
            step()
            return
        except CellError:
            continue


def bin_box(cell: Cell) -> Box:
    """The bin's interior (the workspace's ``bin`` zone); ConfigError when the cell has none."""
    box = next((b for name, b in cell.workspace.low_zones if name == "bin"), None)
    if box is None:
        raise ConfigError("the cell's workspace has no 'bin' zone: seed 001's controller needs the bin's interior "
                          "(WorkspaceLimits.low_zones entry named 'bin')")
    return box
