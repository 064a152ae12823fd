"""Conformance checks of the workspace limits.

Moves below the safe height outside the low zones, above the reach box, and from
inside the bin to inside the tray through the walls are refused with
WorkspaceViolationError and leave the tool still (within 1 mm / 0.1°). Base frame,
metres.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.conformance.check import CheckFailed, Run, require
from binpick.cell.conformance.poses import (
    CLEARANCE_M,
    POSE_TOL_DEG,
    POSE_TOL_M,
    down_pose,
    enter_region,
    fmt_p,
    leave_region,
    low_point,
    point_allowed,
    pose_error,
)
from binpick.cell.description import CellDescription
from binpick.cell.interface import Cell
from binpick.cell.workspace import WorkspaceLimits, segment_points
from binpick.errors import WorkspaceViolationError

__all__ = ["check_refuse_low", "check_refuse_reach", "check_refuse_wall"]


def _expect_refused(cell: Cell, T_target: np.ndarray, what: str) -> str:
    """Command ``T_target`` (the path breaks the limits): WorkspaceViolationError and no motion."""
    before = np.asarray(cell.tool_pose(), float)
    try:
        cell.move_tool(T_target)
    except WorkspaceViolationError as e:
        err: Exception | None = None
        message = str(e)
    except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
        err, message = e, ""
    else:
        raise CheckFailed(f"move_tool to {what} {fmt_p(T_target[:3, 3])} did not raise WorkspaceViolationError")
    mm, deg = pose_error(before, cell.tool_pose())
    require(err is None, f"move_tool to {what} raised {type(err).__name__} ({err}), not WorkspaceViolationError")
    require(mm <= POSE_TOL_M * 1e3 and deg <= POSE_TOL_DEG,
            f"move_tool to {what} raised WorkspaceViolationError but the tool moved {mm:.1f} mm / {deg:.2f}°")
    return f"refused, tool still ({mm:.2f} mm): {message}"


def _below_safe_height_target(desc: CellDescription, ws: WorkspaceLimits) -> np.ndarray:
    """``(3,)`` a point in the reach box, below the safe height and the bin's rim, just outside the bin's walls."""
    b = desc.bin
    z = min(ws.low_z_m, b.rim_z_m) - 0.02
    cx, cy = b.center_xy_m
    (x0, y0), (x1, y1) = b.lo_xy_m - CLEARANCE_M, b.hi_xy_m + CLEARANCE_M
    for p in ([x1, cy, z], [x0, cy, z], [cx, y0, z], [cx, y1, z]):
        p = np.asarray(p, float)
        if ws.reach.contains(p)[0] and not point_allowed(ws, p):
            return p
    raise CheckFailed("found no point in the reach box below the safe height just outside the bin")


def check_refuse_low(run: Run) -> str:
    cell = run.cell
    p = _below_safe_height_target(cell.describe(), cell.workspace)
    return _expect_refused(cell, down_pose(p), "below the safe height outside the low zones")


def check_refuse_reach(run: Run) -> str:
    cell = run.cell
    ws = cell.workspace
    p = np.asarray(cell.tool_pose(), float)[:3, 3].copy()
    p[2] = ws.reach.hi[2] + 0.05
    require(not ws.reach.contains(p)[0], f"{fmt_p(p)} is not outside the reach box")
    return _expect_refused(cell, down_pose(p), "above the reach box")


def check_refuse_wall(run: Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    p_bin, p_tray = low_point(desc.bin, ws), low_point(desc.tray, ws)
    require(point_allowed(ws, p_bin) and point_allowed(ws, p_tray),
            f"the points inside the bin {fmt_p(p_bin)} and the tray {fmt_p(p_tray)} are not both allowed")
    require(ws.violation(segment_points(p_bin, p_tray)) is not None,
            "the workspace lets a straight line from inside the bin to inside the tray pass below the rims")
    enter_region(cell, desc.bin, p_bin)
    detail = _expect_refused(cell, down_pose(p_tray), "inside the tray through the walls")
    leave_region(cell, desc.bin)
    return f"from {fmt_p(p_bin)}: {detail}"
