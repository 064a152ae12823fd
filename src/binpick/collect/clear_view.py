"""Whether the arm at a pose is out of a fixed camera's view of the bin, measured with the camera itself.

A recipe that captures where the arm already is (at the tray, after a place) saves the move home before
every look; that is only safe where the arm hides nothing of the bin. The test: the depth captured with
the tool at the pose differs from the depth captured at home over the bin by no more than two captures
at home differ from each other (sensor noise), plus a small margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell, depth_intrinsics
from binpick.errors import CellError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T
from binpick.perception.empty_bin import bin_mask

__all__ = ["ClearView", "clear_of_view"]

CHANGE_M = 0.01  # a pixel whose depth moved more than this changed
MARGIN = 0.005  # share of the bin's pixels allowed beyond the noise


@dataclass(frozen=True)
class ClearView:
    """The measurement: ``clear``, and the share of the bin's pixels that changed at home (noise) and at
    the pose."""

    clear: bool
    noise_share: float
    pose_share: float


def _changed_share(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    da, db = np.nan_to_num(np.asarray(a, float)), np.nan_to_num(np.asarray(b, float))
    return float(np.mean(np.abs(da - db)[mask] > CHANGE_M)) if mask.any() else 1.0


def clear_of_view(cell: Cell, camera: str, tool_xyz_m: tuple[float, float, float], speed_m_s: float = 1.0
                  ) -> ClearView:
    """Capture ``camera`` twice at home and once with the tool pointing down at ``tool_xyz_m`` (base frame,
    metres), then home again. Not clear when the pose cannot be reached or the camera has no depth."""
    cell.home()
    first = cell.capture(camera)
    again = cell.capture(camera)
    if first.depth_m is None:
        return ClearView(False, 1.0, 1.0)
    b = cell.describe().bin
    mask = bin_mask(depth_intrinsics(first), first.T_base_camera, b, 0.0, b.floor_z_m)
    try:
        cell.move_tool(make_T(R_TOOL_DOWN, np.asarray(tool_xyz_m, float)), speed_m_s)
        at_pose = cell.capture(camera)
    except CellError:
        cell.home()
        return ClearView(False, 1.0, 1.0)
    cell.home()
    noise = _changed_share(first.depth_m, again.depth_m, mask)
    pose = _changed_share(first.depth_m, at_pose.depth_m, mask)
    return ClearView(pose <= 1.5 * noise + MARGIN, noise, pose)
