"""Poses and moves the conformance checks share.

Rigid-transform and pose comparisons with their tolerances, and the moves into
and out of a box (the bin or the tray) over its rim.

Frames and units: base frame, metres, degrees for the reported angles; ``(4, 4)``
homogeneous transforms; a tool pose "down" has its +z (out of the tool) along the
base's -z.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.description import BinRegion, CellDescription
from binpick.cell.interface import Cell
from binpick.cell.workspace import WorkspaceLimits
from binpick.geometry.transforms import R_TOOL_DOWN, make_T, rotation_angle_between

__all__ = ["POSE_TOL_M", "POSE_TOL_DEG", "RIGID_TOL", "CLEARANCE_M", "rigid_transform_problem", "pose_error",
           "pose_close", "fmt_mm", "fmt_p", "down_pose", "point_allowed", "travel_z", "low_point", "enter_region",
           "leave_region"]

POSE_TOL_M = 0.001  # a camera pose or a still tool: within 1 mm …
POSE_TOL_DEG = 0.1  # … and 0.1°
RIGID_TOL = 1e-4  # orthonormality of a rotation block
CLEARANCE_M = 0.05  # above the rim and the safe height, for moves over the bin


def rigid_transform_problem(T: object, name: str = "T") -> str | None:
    """Why ``T`` is not a proper rigid ``(4, 4)`` transform (finite, homogeneous, rotation with
    det +1), or None when it is one."""
    a = np.asarray(T)
    if a.shape != (4, 4):
        return f"{name} has shape {a.shape}, not (4, 4)"
    if not np.issubdtype(a.dtype, np.number) or not np.all(np.isfinite(a)):
        return f"{name} is not finite numbers"
    a = a.astype(float)
    if not np.allclose(a[3], (0.0, 0.0, 0.0, 1.0), atol=1e-9):
        return f"{name}'s last row is {a[3].tolist()}, not [0, 0, 0, 1]"
    R = a[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > RIGID_TOL:
        return f"{name}'s rotation is not orthonormal (|RᵀR − I| = {err:.1e})"
    if np.linalg.det(R) < 0:
        return f"{name}'s rotation is a reflection (det < 0)"
    return None


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """``(millimetres, degrees)`` between two rigid transforms."""
    a, b = np.asarray(T_a, float), np.asarray(T_b, float)
    return (float(np.linalg.norm(a[:3, 3] - b[:3, 3]) * 1e3),
            float(np.degrees(rotation_angle_between(a[:3, :3], b[:3, :3]))))


def pose_close(T_a: np.ndarray, T_b: np.ndarray) -> bool:
    mm, deg = pose_error(T_a, T_b)
    return mm <= POSE_TOL_M * 1e3 and deg <= POSE_TOL_DEG


def fmt_mm(width_m: float) -> str:
    """A width in millimetres, one decimal (no "-0.0")."""
    return f"{round(width_m * 1e3, 1) + 0.0:.1f} mm"


def fmt_p(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in np.asarray(p, float)[:3]) + ") m"


def down_pose(p: np.ndarray) -> np.ndarray:
    """``(4, 4)`` tool pose at ``p`` (3,) pointing straight down."""
    return make_T(R_TOOL_DOWN, np.asarray(p, float))


def point_allowed(ws: WorkspaceLimits, p: np.ndarray) -> bool:
    return bool(ws.allowed(np.asarray(p, float)[None])[0])


def travel_z(desc: CellDescription, ws: WorkspaceLimits) -> float:
    """A height clear of the bin's and the tray's rims and above the safe height, metres."""
    return max(ws.low_z_m, desc.bin.rim_z_m, desc.tray.rim_z_m) + CLEARANCE_M


def low_point(region: BinRegion, ws: WorkspaceLimits) -> np.ndarray:
    """``(3,)`` the middle of a box's inside: centre xy, halfway between floor and rim (and below the safe height)."""
    top = min(region.rim_z_m, ws.low_z_m)
    return np.array([*region.center_xy_m, region.floor_z_m + 0.5 * (top - region.floor_z_m)])


def enter_region(cell: Cell, region: BinRegion, p_low: np.ndarray) -> None:
    """From anywhere above the rims: over the region's centre at travel height, then straight down to ``p_low``."""
    z = travel_z(cell.describe(), cell.workspace)
    cell.move_tool(down_pose(np.r_[region.center_xy_m, z]))
    cell.move_tool(down_pose(p_low))


def leave_region(cell: Cell, region: BinRegion) -> None:
    """Straight up to travel height over the region's centre, then home."""
    z = travel_z(cell.describe(), cell.workspace)
    p = cell.tool_pose()[:3, 3]
    cell.move_tool(down_pose(np.r_[p[:2], z]))
    cell.home()
