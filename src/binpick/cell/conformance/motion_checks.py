"""Conformance checks of the clock and the arm's poses.

``wait`` advances ``time_s`` by the seconds asked and leaves the tool still;
``tool_pose`` is rigid; ``home`` lies inside the workspace; ``reachable_tool_pose``
keeps the position and the tool axis (turning about it only as the tool allows)
and refuses poses out of reach. Base frame; seconds, metres, degrees.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.conformance.check import Run, require
from binpick.cell.conformance.poses import (
    POSE_TOL_DEG,
    POSE_TOL_M,
    down_pose,
    fmt_p,
    point_allowed,
    pose_close,
    pose_error,
    rigid_transform_problem,
    travel_z,
)
from binpick.geometry.transforms import rotation_angle_between

__all__ = ["WAIT_TIMES_S", "check_wait", "check_tool_pose", "check_home", "check_reachable"]

WAIT_TIMES_S = (0.1, 0.5)


def check_wait(run: Run) -> str:
    cell = run.cell
    got = []
    for s in WAIT_TIMES_S:
        T0, t0 = cell.tool_pose(), cell.time_s()
        cell.wait(s)
        dt = cell.time_s() - t0
        require(abs(dt - s) <= run.time_tol_s,
                f"wait({s}) advanced time_s() by {dt:.4f} s, not {s} s within {run.time_tol_s} s (seconds?)")
        mm, deg = pose_error(T0, cell.tool_pose())
        require(pose_close(T0, cell.tool_pose()), f"the tool moved {mm:.2f} mm / {deg:.3f}° during wait({s})")
        got.append(f"wait({s}) → +{dt:.3f} s")
    return ", ".join(got) + ", tool still"


def check_tool_pose(run: Run) -> str:
    T = run.cell.tool_pose()
    why = rigid_transform_problem(T, "tool_pose()")
    require(why is None, why or "")
    return f"rigid, at {fmt_p(np.asarray(T)[:3, 3])}"


def check_home(run: Run) -> str:
    cell = run.cell
    cell.home()
    T = np.asarray(cell.tool_pose(), float)
    why = rigid_transform_problem(T, "tool_pose()")
    require(why is None, why or "")
    require(point_allowed(cell.workspace, T[:3, 3]),
            f"home leaves the tool at {fmt_p(T[:3, 3])}, outside the workspace")
    run.home_pose = T
    return f"home at {fmt_p(T[:3, 3])}, inside the workspace"


def check_reachable(run: Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    T = down_pose(np.r_[desc.bin.center_xy_m, travel_z(desc, ws)])
    require(point_allowed(ws, T[:3, 3]), f"the pose above the bin {fmt_p(T[:3, 3])} is outside the workspace")
    notes = []
    for search in (True, False):
        r = cell.reachable_tool_pose(T.copy(), yaw_search=search)
        notes.append(f"yaw_search={search} → " + ("None" if r is None else _reachable_variant(T, r, search,
                                                                                              cell.tool_kind)))
    T_out = down_pose(np.r_[desc.bin.center_xy_m, ws.reach.hi[2] + 0.1])
    r = cell.reachable_tool_pose(T_out)
    require(r is None, f"a pose above the reach box {fmt_p(T_out[:3, 3])} gave a reachable variant, not None")
    return "above the bin: " + ", ".join(notes) + "; above the reach box → None"


def _reachable_variant(T: np.ndarray, r: object, search: bool, tool_kind: str) -> str:
    """Check a returned variant of T: rigid, same position and tool axis, turned only about it
    (a jaw by 0 or a half turn; not at all without ``search``); a note of its yaw."""
    why = rigid_transform_problem(r, "reachable_tool_pose()")
    require(why is None, why or "")
    R = np.asarray(r, float)
    mm = float(np.linalg.norm(R[:3, 3] - T[:3, 3]) * 1e3)
    axis_deg = float(np.degrees(np.arccos(np.clip(R[:3, 2] @ T[:3, 2], -1.0, 1.0))))
    require(mm <= POSE_TOL_M * 1e3 and axis_deg <= POSE_TOL_DEG,
            f"reachable_tool_pose() moved the pose {mm:.2f} mm / tilted its axis {axis_deg:.3f}°")
    yaw = float(np.degrees(rotation_angle_between(T[:3, :3], R[:3, :3])))
    if not search:
        require(yaw <= POSE_TOL_DEG, f"yaw_search=False turned the pose by {yaw:.2f}°")
    elif tool_kind == "jaw":
        require(min(yaw, abs(180.0 - yaw)) <= POSE_TOL_DEG, f"a jaw pose turned by {yaw:.2f}°, not 0° or 180°")
    return f"4x4 turned {yaw:.0f}°"


def check_recover(run: Run) -> str:
    """``recover()`` without a protective stop: the tool off and at home."""
    cell = run.cell
    cell.recover()
    if cell.tool_kind == "suction":
        require(not cell.vacuum_sealed(), "vacuum_sealed() is True after recover()")
    if run.home_pose is not None:
        mm, deg = pose_error(run.home_pose, cell.tool_pose())
        require(pose_close(run.home_pose, cell.tool_pose()), f"recover() left the tool {mm:.1f} mm / {deg:.2f}° "
                                                              "from the home pose")
    return "tool off, at home"
