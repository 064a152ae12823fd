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
from binpick.cell.workspace import segment_points
from binpick.errors import CellError, ProtectiveStopError
from binpick.geometry.transforms import R_TOOL_DOWN, R_align_z, make_T



@dataclass(frozen=True)
class SuctionPickConfig:
    approach_m: float = 0.10  # stand-off along the normal before the final descent
    press_m: float = 0.003  # how far past the surface the descent may go before it gives up
    overtravel_m: float = 0.0  # extra guarded travel past T_grasp, for surfaces known only to ± this
    transit_z_m: float = 0.26  # tool height for moves between bin and tray
    descend_speed_m_s: float = 0.08
    lift_speed_m_s: float = 0.25
    transit_speed_m_s: float = 0.8
    seal_wait_s: float = 0.25
    release_wait_s: float = 0.3
    place_xy_m: tuple[float, float] = (0.05, 0.50)
    place_z_m: float = 0.25
    direct_approach: bool = False  # from where the tool is straight to the stand-off when that path is allowed


@dataclass(frozen=True)
class PickPlan:
    T_above: np.ndarray  # over the stand-off at transit height, tool pointing straight down
    T_pre: np.ndarray  # stand-off pose, tool +z along −normal
    T_grasp: np.ndarray  # lip on (slightly past) the surface
    T_end: np.ndarray  # where the guarded descent gives up: T_grasp plus the over-travel that stays in the workspace


@dataclass(frozen=True)
class PickOutcome:
    success: bool
    reason: str  # "picked", "no_seal", "dropped_during_lift", "dropped_in_transport", "motion_failed: …",
    # "protective_stop: …" (the robot was recovered and homed)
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
    # A part tilted towards a wall leaves less room: shorten the stand-off until it fits.
    for fraction in (1.0, 0.7, 0.5, 0.3):
        T_pre = T_grasp.copy()
        T_pre[:3, 3] = np.asarray(point_m) + fraction * cfg.approach_m * n
        if cell.reachable_tool_pose(T_pre, yaw_search=False) is None:
            continue
        T_above = pointing_down_above(T_pre, cfg.transit_z_m)
        T_lift = pointing_down_above(T_grasp, cfg.transit_z_m)
        route = np.vstack([_tcp_segment(T_above, T_pre), _tcp_segment(T_pre, T_grasp), _tcp_segment(T_grasp, T_lift)])
        if cell.workspace.violation(route) is None and all(
            cell.reachable_tool_pose(T, yaw_search=False) is not None for T in (T_above, T_lift)
        ):
            return PickPlan(T_above, T_pre, T_grasp, _descent_end(cell, T_grasp, cfg.overtravel_m))
    return None


def _descent_end(cell: Cell, T_grasp: np.ndarray, overtravel_m: float) -> np.ndarray:
    """``T_grasp`` past the surface by ``overtravel_m``, shortened until the path stays in the workspace (a part
    tilted towards a wall leaves no room beyond it; the move would be refused there)."""
    for fraction in (1.0, 0.5, 0.25):
        T_end = _past(T_grasp, fraction * overtravel_m)
        if cell.workspace.violation(_tcp_segment(T_grasp, T_end)) is None:
            return T_end
    return T_grasp


def _tcp_segment(T0: np.ndarray, T1: np.ndarray) -> np.ndarray:
    return segment_points(T0[:3, 3], T1[:3, 3])


def pointing_down_above(T: np.ndarray, z_m: float) -> np.ndarray:
    """T moved up to height z_m and untilted: tool +z straight down, same heading."""
    x = T[:3, 0].copy()
    x[2] = 0.0
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([x, np.cross(z, x), z])
    return make_T(R, np.r_[T[:2, 3], max(z_m, T[2, 3])])


def execute_suction_pick(cell: Cell, plan: PickPlan, cfg: SuctionPickConfig) -> PickOutcome:
    """Run a planned pick to the tray and say how it ended."""
    t0 = cell.time_s()

    def done(success: bool, reason: str) -> PickOutcome:
        return PickOutcome(success, reason, cell.time_s() - t0)

    try:
        lift_to_transit(cell, cfg)
        if not (cfg.direct_approach and _direct_path_ok(cell, plan.T_pre)):
            cell.move_tool(plan.T_above, cfg.transit_speed_m_s)
        cell.move_tool(plan.T_pre, cfg.transit_speed_m_s)
        # Vacuum on before contact and stop the descent at the seal, as industrial
        # pickers do: pressing on past it tips parts that rest on a neighbour.
        cell.set_suction(True)
        if not cell.move_tool_until_sealed(plan.T_end, cfg.descend_speed_m_s):
            cell.wait(cfg.seal_wait_s)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            cell.move_tool(plan.T_pre, cfg.lift_speed_m_s)
            return done(False, "no_seal")
        # Lift straight up, not back along the normal: a tilted part often leans
        # its low edge against a wall or a neighbour, and backing out along the
        # normal would drive that edge into it.
        lift_to_transit(cell, cfg)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            return done(False, "dropped_during_lift")
        cell.move_tool(make_T(R_TOOL_DOWN, np.r_[cfg.place_xy_m, cfg.place_z_m]), cfg.transit_speed_m_s)
        if not cell.vacuum_sealed():
            cell.set_suction(False)
            return done(False, "dropped_in_transport")
        cell.set_suction(False)
        cell.wait(cfg.release_wait_s)
        return done(True, "picked")
    except ProtectiveStopError as e:  # the robot holds until recovered: clear the stop, suction off, home
        try:
            cell.recover()
        except CellError as again:
            return done(False, f"protective_stop: {e}; recovery failed: {again}")
        return done(False, f"protective_stop: {e}")
    except CellError as e:
        cell.set_suction(False)
        _recover(cell, cfg)
        return done(False, f"motion_failed: {e}")


DIRECT_PATH_MARGIN_M = 0.015
"""How far inside the workspace limits a direct (diagonal) approach keeps: at transit speed the measured tool
runs up to ~5 mm below the commanded line over the bin's rim (bench compare counted those excursions)."""


def _direct_path_ok(cell: Cell, T_goal: np.ndarray, samples: int = 6) -> bool:
    """Whether the straight move from the tool's pose to ``T_goal`` stays ``DIRECT_PATH_MARGIN_M`` inside the
    workspace and within the arm's reach (IK at ``samples`` poses along it, the goal's orientation): near the
    arm's base a straight line can pass where no joint solution exists."""
    here = cell.tool_pose()[:3, 3]
    if cell.workspace.tightened(DIRECT_PATH_MARGIN_M).violation(segment_points(here, T_goal[:3, 3])) is not None:
        return False
    for f in np.linspace(0.0, 1.0, samples + 2)[1:-1]:
        T = T_goal.copy()
        T[:3, 3] = here + f * (T_goal[:3, 3] - here)
        if cell.reachable_tool_pose(T, yaw_search=False) is None:
            return False
    return True


def _past(T_grasp: np.ndarray, overtravel_m: float) -> np.ndarray:
    """``T_grasp`` moved ``overtravel_m`` further along the tool's approach axis (+z)."""
    T = T_grasp.copy()
    T[:3, 3] += overtravel_m * T[:3, 2]
    return T


def lift_to_transit(cell: Cell, cfg: SuctionPickConfig) -> None:
    """Rise straight up to the transit height, turning the tool to point down on the way
    (a tilted tool high over the far side of the bin is out of the arm's reach)."""
    T = cell.tool_pose()
    if T[2, 3] < cfg.transit_z_m - 0.005:
        cell.move_tool(pointing_down_above(T, cfg.transit_z_m), cfg.lift_speed_m_s)


def _recover(cell: Cell, cfg: SuctionPickConfig) -> None:
    """After a failed motion: back up to transit height, else home (best effort)."""
    for step in (lambda: lift_to_transit(cell, cfg), cell.home):
        try:
            step()
            return
        except CellError:
            continue
