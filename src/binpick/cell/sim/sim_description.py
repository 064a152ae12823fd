"""The :class:`~binpick.cell.description.CellDescription` of a simulated cell, from its config and measured poses.

Fixed cameras (the overhead one) are described at their pose in the base frame,
wrist cameras on the tool (``T_tool_camera``); the tool's float parameters, the
bin and the tray come from the config. Frames: the base frame is MuJoCo's world
frame; poses are ``(4, 4)`` homogeneous transforms in metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from binpick.cell.description import BinRegion, CameraModel, CellDescription, ToolDescription
from binpick.cell.sim.config import CAMERA_NAMES, SimCellConfig
from binpick.cell.sim.render import CameraSetup
from binpick.geometry.transforms import invert_T

__all__ = ["FIXED_CAMERAS", "sim_description"]

FIXED_CAMERAS = ("overhead",)  # the others ride on the tool
TRAY_FLOOR_Z_M = 0.01


def sim_description(config: SimCellConfig, setups: Mapping[str, CameraSetup],
                    T_base_camera: Mapping[str, np.ndarray], T_base_tool: np.ndarray) -> CellDescription:
    """The description of a cell of ``config``: its cameras (in :data:`CAMERA_NAMES` order) as configured
    (``setups``: their intrinsics, a separate depth sensor's too), each at its measured ``T_base_camera``
    (fixed cameras) or at ``inv(T_base_tool) @ T_base_camera`` on the tool; the tool, the bin and the tray."""
    cameras = []
    for name in CAMERA_NAMES:
        setup = setups[name]
        fixed = name in FIXED_CAMERAS
        T = np.asarray(T_base_camera[name], float)
        cameras.append(CameraModel(name, setup.intrinsics, "fixed" if fixed else "tool",
                                   T if fixed else invert_T(np.asarray(T_base_tool, float)) @ T,
                                   setup.config.has_depth, setup.depth_intrinsics))
    b, tool = config.bin, config.tool
    return CellDescription(
        tuple(cameras), ToolDescription(tool.kind, {k: v for k, v in tool.identity().items() if isinstance(v, float)}),
        BinRegion(b.center_xy_m, b.inner_size_m, b.floor_thickness_m, b.wall_height_m),
        BinRegion(b.tray_center_xy_m, b.tray_inner_size_m, TRAY_FLOOR_Z_M, b.tray_wall_height_m))
