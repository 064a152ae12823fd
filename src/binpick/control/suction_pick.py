"""One suction pick, executed through the Cell interface: shared by every policy.

approach along the surface normal → descend → suction on → verify vacuum →
lift → transit → verify → release over the tray. Every step that can fail
returns an outcome with its reason instead of raising, so a policy can retry
or skip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell
from binpick.errors import CellError
from binpick.geometry.transforms import R_align_z, make_T

DOWN = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class SuctionPickConfig:
    approach_m: float = 0.10  # stand-off along the normal before the final descent
    press_m: float = 0.003  # how far past the surface the lip is commanded, to make contact
    transit_z_m: float = 0.32  # tool height for moves between bin and tray
    descend_speed_m_s: float = 0.08
    lift_speed_m_s: float = 0.25
    transit_speed_m_s: float = 0.8
    seal_wait_s: float = 0.25
    release_wait_s: float = 0.3
    place_xy_m: tuple[float, float] = (0.05, 0.50)
    place_z_m: float = 0.25


@dataclass(frozen=True)
class PickPlan:
    T_pre: np.ndarray  # stand-off pose, tool +z along −normal
    T_grasp: np.ndarray  # lip on (slightly past) the surface


@dataclass(frozen=True)
class PickOutcome:
    success: bool
    reason: str  # "picked", "no_seal", "dropped_during_lift", "dropped_in_transport", "motion_failed: …"
    sim_s: float


def plan_suction_pick(cell: Cell, point_m: np.ndarray, normal: np.ndarray, cfg: SuctionPickConfig) -> PickPlan | None:
    """Collision-free stand-off and grasp poses for a surface point, or None.

    The grasp pose is searched over tool yaw (the cup is round; the camera bar
    is not); the stand-off pose keeps the yaw that worked.
    """
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    R = R_align_z(-n)
    T_grasp = cell.reachable_tool_pose(make_T(R, np.asarray(point_m) - cfg.press_m * n), yaw_search=True)
    if T_grasp is None:
        return None
    T_pre = T_grasp.copy()
    T_pre[:3, 3] = np.asarray(point_m) + cfg.approach_m * n
    if cell.reachable_tool_pose(T_pre, yaw_search=False) is None:
        return None
    return PickPlan(T_pre, T_grasp)


def execute_suction_pick(cell: Cell, plan: PickPlan, cfg: SuctionPickConfig) -> PickOutcome:
    """Run a planned pick to the tray and say how it ended."""
    t0 = cell.time_s()

    def done(success: bool, reason: str) -> PickOutcome:
        return PickOutcome(success, reason, cell.time_s() - t0)

    try:
        _travel_above(cell, plan.T_pre, cfg)
        cell.move_tool(plan.T_pre, cfg.transit_speed_m_s)
        cell.move_tool(plan.T_grasp, cfg.descend_speed_m_s)
        cell.set_suction(True)
        cell.wait(cfg.seal_wait_s)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            cell.move_tool(plan.T_pre, cfg.lift_speed_m_s)
            return done(False, "no_seal")
        cell.move_tool(plan.T_pre, cfg.lift_speed_m_s)
        _lift_to_transit(cell, cfg)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            return done(False, "dropped_during_lift")
        cell.move_tool(make_T(DOWN, np.r_[cfg.place_xy_m, cfg.place_z_m]), cfg.transit_speed_m_s)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            return done(False, "dropped_in_transport")
        cell.set_suction(False)
        cell.wait(cfg.release_wait_s)
        return done(True, "picked")
    except CellError as e:
        cell.set_suction(False)
        _recover(cell, cfg)
        return done(False, f"motion_failed: {e}")


def _travel_above(cell: Cell, T_target: np.ndarray, cfg: SuctionPickConfig) -> None:
    """Go to the transit height, then over the target at transit height."""
    _lift_to_transit(cell, cfg)
    T = T_target.copy()
    T[2, 3] = max(T_target[2, 3], cfg.transit_z_m)
    cell.move_tool(T, cfg.transit_speed_m_s)


def _lift_to_transit(cell: Cell, cfg: SuctionPickConfig) -> None:
    T = cell.tool_pose()
    if T[2, 3] < cfg.transit_z_m - 0.005:
        T[2, 3] = cfg.transit_z_m
        cell.move_tool(T, cfg.lift_speed_m_s)


def _recover(cell: Cell, cfg: SuctionPickConfig) -> None:
    """After a failed motion: back up to transit height if possible (best effort)."""
    try:
        _lift_to_transit(cell, cfg)
    except CellError:
        pass
