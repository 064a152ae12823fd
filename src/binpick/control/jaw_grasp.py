"""One top-down parallel-jaw grasp through the Cell interface (seed 003 §III-C): shared by the
self-supervised data collection and the ``selfsup-grasp`` recipe.

A grasp is an image pixel, an angle in the image and the depth there (the
paper's "three-dimensional position and a single attitude"): the tool's z axis
is the camera's optical axis ("the Z axis of gripper is always perpendicular
to the camera photography plane"), its closing axis the image angle's
direction carried onto the plane of the grasp point (:func:`closing_axis`).

Execution (§III-C steps 1–6): open the jaws → above the grasp at the stand-off →
guarded descent until the finger tips are ``depth_below_surface_m`` under the
surface point, or push on something (a wrist force guard) → close → lift →
the grip check after ``hold_s`` (the paper: "the pressure sensor … can feel the
constant pressure") → over the tray → open. Every step that can fail returns a
:class:`~binpick.control.suction_pick.PickOutcome` with its reason instead of
raising.

Frames and units: base frame, metres, radians; image angles from +u towards +v
(v down), modulo π (:mod:`binpick.perception.grasp_angles`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell
from binpick.cell.workspace import segment_points
from binpick.control.suction_pick import PickOutcome, lift_to_transit
from binpick.errors import CellError, ConfigError
from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays
from binpick.geometry.transforms import make_T

__all__ = ["JawGraspConfig", "JawGrasp", "closing_axis", "jaw_grasp_pose", "plan_jaw_grasp", "grasp_and_lift",
           "move_to_stand_off", "execute_jaw_grasp"]


@dataclass(frozen=True)
class JawGraspConfig:
    """Heights, speeds and waits of a jaw grasp (metres, m/s, seconds).

    Attributes:
        approach_m: stand-off above the grasp along the tool axis before the guarded descent.
        depth_below_surface_m: the finger tips go this far past the surface point (the paper's
            fingers close around the object, not on its top): past a lying can's widest line
            (20 mm under its top), which a shallower grasp squeezes upwards out of the jaws.
        floor_clearance_m: … but stop this high above the bin floor.
        guard_force_n: the descent stops when the fingers push on something this hard.
        lift_m: lift after closing before the grip check.
        hold_s: wait after the lift before the grip check (a part about to slip has slipped). With
            10 cm and 0.3 s, 9 of 31 grasps the check passed were dropped on the way to the tray.
        transit_z_m, transit_speed_m_s, lift_speed_m_s, descend_speed_m_s: moves.
        place_xy_m, place_z_m, release_wait_s: where and how the part is let go.
    """

    approach_m: float = 0.10
    depth_below_surface_m: float = 0.025
    floor_clearance_m: float = 0.002
    guard_force_n: float = 2.0
    lift_m: float = 0.15
    hold_s: float = 0.5
    transit_z_m: float = 0.26
    transit_speed_m_s: float = 0.8
    lift_speed_m_s: float = 0.25
    descend_speed_m_s: float = 0.1
    place_xy_m: tuple[float, float] = (0.05, 0.50)
    place_z_m: float = 0.25
    release_wait_s: float = 0.3

    def __post_init__(self) -> None:
        for name in ("approach_m", "lift_m", "guard_force_n", "descend_speed_m_s", "lift_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"JawGraspConfig.{name} must be positive, got {getattr(self, name)}")
        if self.depth_below_surface_m < 0 or self.floor_clearance_m < 0 or self.hold_s < 0:
            raise ConfigError("JawGraspConfig: depth_below_surface_m, floor_clearance_m and hold_s must be >= 0")


@dataclass(frozen=True, eq=False)
class JawGrasp:
    """A planned grasp: ``T_pre`` (stand-off) and ``T_grasp`` (finger tips at the grasp depth), both
    ``(4, 4)`` ``T_base_tool``, closing along their x axis; the jaws open to ``opening_m`` for the descent
    (None: the whole stroke)."""

    T_pre: np.ndarray
    T_grasp: np.ndarray
    opening_m: float | None = None


def closing_axis(theta_rad: float, uv_px: np.ndarray, intr: CameraIntrinsics, T_base_camera: np.ndarray,
                 point_m: np.ndarray) -> np.ndarray:
    """``(3,)`` unit base-frame direction of a jaw closing at image angle ``theta_rad`` through pixel
    ``uv_px``: the image segment from ``uv`` along ``(cos θ, sin θ)`` carried through the camera onto
    the plane through ``point_m`` perpendicular to the optical axis (lens distortion removed)."""
    uv = np.asarray(uv_px, float).reshape(2)
    step = np.array([np.cos(theta_rad), np.sin(theta_rad)])
    rays = pixels_to_rays(np.stack([uv - step, uv + step]), intr)  # (2, 3) camera frame, z = 1
    depth = float((np.linalg.inv(T_base_camera) @ np.r_[np.asarray(point_m, float), 1.0])[2])
    ends = T_base_camera[:3, :3] @ (depth * rays).T  # the two points, base-frame offsets from the centre
    d = ends[:, 1] - ends[:, 0]
    z = T_base_camera[:3, 2]
    d = d - z * float(d @ z)
    return d / np.linalg.norm(d)


def jaw_grasp_pose(point_m: np.ndarray, tool_z: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """``(4, 4)`` ``T_base_tool`` with the TCP (between the finger tips) at ``point_m``, +z along
    ``tool_z`` (the approach direction) and x along ``closing`` (made perpendicular to z)."""
    z = np.asarray(tool_z, float) / np.linalg.norm(tool_z)
    x = np.asarray(closing, float) - z * float(np.asarray(closing, float) @ z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("the closing axis is parallel to the approach direction")
    x /= np.linalg.norm(x)
    return make_T(np.column_stack([x, np.cross(z, x), z]), np.asarray(point_m, float))


def plan_jaw_grasp(cell: Cell, surface_m: np.ndarray, tool_z: np.ndarray, closing: np.ndarray, floor_z_m: float,
                   cfg: JawGraspConfig, opening_m: float | None = None) -> JawGrasp | None:
    """A reachable, workspace-safe grasp at the surface point ``surface_m``: the tips
    ``depth_below_surface_m`` past it along ``tool_z`` (no lower than ``floor_clearance_m`` over the
    floor), the stand-off ``approach_m`` back; the grasp turned half a turn about its axis when that is
    what the arm reaches (the same grasp for two symmetric fingers); the jaws opened to ``opening_m`` (None:
    fully). None when neither is."""
    z = np.asarray(tool_z, float) / np.linalg.norm(tool_z)
    tip = np.asarray(surface_m, float) + cfg.depth_below_surface_m * z
    lowest = floor_z_m + cfg.floor_clearance_m
    if tip[2] < lowest and z[2] < -1e-6:
        tip = tip + z * (lowest - tip[2]) / z[2]
    for flip in (1.0, -1.0):
        T_grasp = jaw_grasp_pose(tip, z, flip * np.asarray(closing, float))
        T_pre = T_grasp.copy()
        T_pre[:3, 3] -= cfg.approach_m * z
        if any(cell.reachable_tool_pose(T, yaw_search=False) is None for T in (T_grasp, T_pre)):
            continue
        lift = T_grasp.copy()
        lift[2, 3] += cfg.lift_m
        route = np.vstack([segment_points(T_pre[:3, 3], T_grasp[:3, 3]), segment_points(T_grasp[:3, 3], lift[:3, 3])])
        if cell.workspace.violation(route) is None:
            return JawGrasp(T_pre, T_grasp, opening_m)
    return None


def grasp_and_lift(cell: Cell, grasp: JawGrasp, cfg: JawGraspConfig) -> PickOutcome:
    """From the stand-off: guarded descent, close, lift ``lift_m``, wait, grip check (the
    self-supervised label). ``success`` means held; the part stays in the jaws."""
    t0 = cell.time_s()
    try:
        if grasp.opening_m is None:
            cell.open_jaws()
        else:
            cell.set_jaw_opening(grasp.opening_m)
        cell.move_tool_until_contact(grasp.T_grasp, cfg.descend_speed_m_s, cfg.guard_force_n)
        cell.close_jaws()
        up = cell.tool_pose()
        up[2, 3] += cfg.lift_m
        cell.move_tool(up, cfg.lift_speed_m_s)
        cell.wait(cfg.hold_s)
    except CellError as e:
        return PickOutcome(False, f"motion_failed: {e}", cell.time_s() - t0)
    held = cell.grip_held()
    return PickOutcome(held, "held" if held else "no_grip", cell.time_s() - t0)


def move_to_stand_off(cell: Cell, grasp: JawGrasp, cfg: JawGraspConfig) -> None:
    """Up to the transit height, over the grasp's stand-off and down to it; raises CellError (a refused
    or failed move)."""
    lift_to_transit(cell, cfg)  # type: ignore[arg-type]  # needs only transit_z_m and lift_speed_m_s
    above = grasp.T_pre.copy()
    above[2, 3] = max(cfg.transit_z_m, above[2, 3])
    cell.move_tool(above, cfg.transit_speed_m_s)
    cell.move_tool(grasp.T_pre, cfg.transit_speed_m_s)


def execute_jaw_grasp(cell: Cell, grasp: JawGrasp, cfg: JawGraspConfig) -> PickOutcome:
    """The whole pick: to the stand-off through the transit height, :func:`grasp_and_lift`, over the
    tray (grip checked again on arrival), open."""
    t0 = cell.time_s()

    def done(success: bool, reason: str) -> PickOutcome:
        return PickOutcome(success, reason, cell.time_s() - t0)

    try:
        move_to_stand_off(cell, grasp, cfg)
    except CellError as e:
        return done(False, f"motion_failed: {e}")
    outcome = grasp_and_lift(cell, grasp, cfg)
    if not outcome.success:
        _release_and_rise(cell, cfg)
        return done(False, outcome.reason)
    try:
        lift_to_transit(cell, cfg)  # type: ignore[arg-type]
        if not cell.grip_held():
            _release_and_rise(cell, cfg)
            return done(False, "dropped_during_lift")
        down = make_T(np.diag([1.0, -1.0, -1.0]), np.r_[cfg.place_xy_m, cfg.place_z_m])
        cell.move_tool(down, cfg.transit_speed_m_s)
        held = cell.grip_held()
        cell.open_jaws()
        cell.wait(cfg.release_wait_s)
        return done(held, "picked" if held else "dropped_in_transport")
    except CellError as e:
        _release_and_rise(cell, cfg)
        return done(False, f"motion_failed: {e}")


def _release_and_rise(cell: Cell, cfg: JawGraspConfig) -> None:
    """Open and back up to the transit height (best effort: home when that fails)."""
    for step in (cell.open_jaws, lambda: lift_to_transit(cell, cfg), cell.home):  # type: ignore[arg-type]
        try:
            step()
            if step is not cell.open_jaws:
                return
        except CellError:
            continue
