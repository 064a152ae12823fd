"""Conformance checks of the tool, suction cup or parallel-jaw gripper.

Suction: the pump and the pressure switch in free air, switching off twice, a
guarded move onto the bin floor. Jaw: fully open, closed in free air with no grip.
Either: the other tool's calls raise ConfigError. Widths in metres, reported in
millimetres; speeds in metres per second.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.conformance.check import CheckFailed, Run, require
from binpick.cell.conformance.poses import down_pose, enter_region, fmt_mm, leave_region, point_allowed
from binpick.cell.description import BinRegion, CellDescription
from binpick.cell.interface import Cell
from binpick.cell.workspace import WorkspaceLimits
from binpick.errors import ConfigError

__all__ = ["JAW_OPENING_TOL_M", "GUARD_SPEED_M_S", "check_suction_free_air", "check_suction_off_idempotent",
           "check_suction_refuses_jaw_calls", "check_suction_floor", "jaw_param", "check_jaw_open",
           "check_jaw_close", "check_jaw_refuses_suction_calls"]

JAW_OPENING_TOL_M = 0.003
GUARD_SPEED_M_S = 0.05


def _expect_config_errors(cell: Cell, calls: dict[str, Callable[[], object]]) -> str:
    wrong = []
    for name, call in calls.items():
        try:
            call()
        except ConfigError:
            continue
        except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
            wrong.append(f"{name} raised {type(e).__name__}")
            continue
        wrong.append(f"{name} did not raise")
    require(not wrong, f"{cell.tool_kind} tool, calls for the other tool must raise ConfigError: " + "; ".join(wrong))
    return f"ConfigError from {', '.join(calls)}"


def check_suction_free_air(run: Run) -> str:
    cell = run.cell
    cell.set_suction(False)
    require(not cell.vacuum_sealed(), "vacuum_sealed() is not False with the pump off")
    cell.set_suction(True)
    cell.wait(0.2)
    sealed = bool(cell.vacuum_sealed())
    cell.set_suction(False)
    require(not sealed, "vacuum_sealed() is not False in free air with the pump on")
    return "unsealed with the pump off and in free air with it on"


def check_suction_off_idempotent(run: Run) -> str:
    cell = run.cell
    for _ in range(2):
        cell.set_suction(False)
        require(not cell.vacuum_sealed(), "vacuum_sealed() is not False after set_suction(False)")
    return "set_suction(False) twice: no error, unsealed"


def check_suction_refuses_jaw_calls(run: Run) -> str:
    cell = run.cell
    T = np.asarray(cell.tool_pose(), float)
    return _expect_config_errors(cell, {
        "set_jaw_opening": lambda: cell.set_jaw_opening(0.01), "open_jaws": cell.open_jaws,
        "close_jaws": cell.close_jaws, "jaw_opening_m": cell.jaw_opening_m, "grip_held": cell.grip_held,
        "move_tool_until_contact": lambda: cell.move_tool_until_contact(T.copy()),
    })


def _floor_target_z(b: BinRegion, ws: WorkspaceLimits) -> float:
    """The lowest of 3 mm into the floor, 1 mm into it, or on it that the workspace allows at the bin's centre."""
    for dz in (-0.003, -0.001, 0.0):
        if point_allowed(ws, np.r_[b.center_xy_m, b.floor_z_m + dz]):
            return b.floor_z_m + dz
    raise CheckFailed(f"the workspace does not let the tool reach the bin floor (z = {b.floor_z_m:.3f} m) "
                      "at the bin's centre")


def check_suction_floor(run: Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    b = desc.bin
    z_goal = _floor_target_z(b, ws)
    cell.set_suction(False)
    enter_region(cell, b, np.r_[b.center_xy_m, b.floor_z_m + min(0.03, 0.5 * (b.rim_z_m - b.floor_z_m))])
    cell.set_suction(True)
    returned = bool(cell.move_tool_until_sealed(down_pose(np.r_[b.center_xy_m, z_goal]), GUARD_SPEED_M_S))
    sealed, z = bool(cell.vacuum_sealed()), float(cell.tool_pose()[2, 3])
    cell.set_suction(False)
    released = bool(cell.vacuum_sealed())
    leave_region(cell, b)
    require(returned == sealed, f"move_tool_until_sealed returned {returned!r} but vacuum_sealed() reads {sealed!r}")
    require(not released, "vacuum_sealed() still reads True after set_suction(False)")
    if sealed:
        require(z <= b.rim_z_m, f"sealed at z = {z:.3f} m, above the bin's rim")
        where = "on the floor" if z <= b.floor_z_m + 0.006 else "above the floor (on something in the bin?)"
        return f"stopped sealed {where} at z = {z:.4f} m (floor {b.floor_z_m:.3f} m); released: unsealed"
    require(run.floor_seals is not True, f"did not seal on the bin floor (stopped at z = {z:.4f} m)")
    require(abs(z - max(z_goal, b.floor_z_m)) <= 0.005,
            f"the unsealed guarded move ended at z = {z:.4f} m, not on the floor ({b.floor_z_m:.3f} m)")
    return (f"reached the floor at z = {z:.4f} m unsealed: this cell's switch does not read sealed on the bare "
            "floor; released: unsealed")


def jaw_param(desc: CellDescription, key: str, default: float | None = None) -> float:
    v = desc.tool.params.get(key, default)
    require(v is not None, f"describe().tool.params has no {key}")
    return float(v)


def check_jaw_open(run: Run) -> str:
    cell = run.cell
    w_max = jaw_param(cell.describe(), "jaw_max_opening_m")
    cell.open_jaws()
    w = float(cell.jaw_opening_m())
    require(abs(w - w_max) <= JAW_OPENING_TOL_M,
            f"open_jaws() gives jaw_opening_m() = {fmt_mm(w)}, not the described {fmt_mm(w_max)}")
    return f"open: {fmt_mm(w)} (max {fmt_mm(w_max)})"


def check_jaw_close(run: Run) -> str:
    cell = run.cell
    w_min = jaw_param(cell.describe(), "jaw_min_opening_m", 0.0)
    cell.close_jaws()
    w, held = float(cell.jaw_opening_m()), bool(cell.grip_held())
    cell.open_jaws()
    require(w <= w_min + JAW_OPENING_TOL_M,
            f"close_jaws() in free air leaves {fmt_mm(w)} open (closed is {fmt_mm(w_min)})")
    require(not held, "grip_held() is not False with the jaws shut on nothing")
    return f"closed in free air: {fmt_mm(w)}, grip_held() False"


def check_jaw_refuses_suction_calls(run: Run) -> str:
    cell = run.cell
    T = np.asarray(cell.tool_pose(), float)
    return _expect_config_errors(cell, {
        "set_suction(True)": lambda: cell.set_suction(True), "set_suction(False)": lambda: cell.set_suction(False),
        "vacuum_sealed": cell.vacuum_sealed,
        "move_tool_until_sealed": lambda: cell.move_tool_until_sealed(T.copy()),
    })
