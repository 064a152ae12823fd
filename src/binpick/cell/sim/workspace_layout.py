"""The workspace limits of the default cell, derived from its bin, tray and tool."""

from __future__ import annotations

import numpy as np

from binpick.cell.sim.config import BinConfig
from binpick.cell.sim.config import ToolGeometry
from binpick.cell.workspace import Box, WorkspaceLimits, limits_over_regions

WALL_CLEARANCE_M = 0.03  # how far above the bin rim the tool may travel freely
SIDE_CLEARANCE_M = 0.003  # gap kept between the cup's rim and a wall inside the bin
FLOOR_PRESS_M = 0.005  # a cup may be pressed this far past the floor's surface (its bellows give)


def cell_workspace(bin_cfg: BinConfig, tool: ToolGeometry) -> WorkspaceLimits:
    """Reach box around the arm; low (below the rim) only inside the bin or the tray.

    The low zones keep the tool's footprint (the cup, or the open fingers at any yaw)
    clear of the walls; rigid finger tips may reach the floor but not be pressed past it.
    """
    shrink = tool.footprint_radius_m + SIDE_CLEARANCE_M
    press = FLOOR_PRESS_M if tool.kind == "suction" else 0.0
    low_z = bin_cfg.wall_height_m + WALL_CLEARANCE_M
    return limits_over_regions(
        Box((-0.30, -0.60, 0.0), (0.90, 0.80, 1.00)), low_z,
        (("bin", bin_cfg.center_xy_m, bin_cfg.inner_size_m, bin_cfg.floor_thickness_m),
         ("tray", bin_cfg.tray_center_xy_m, bin_cfg.tray_inner_size_m, 0.01)),
        shrink, press)


def in_box_xy(p: np.ndarray, center_xy, size_xy) -> bool:
    """Whether point p (3,) lies over the rectangle centred at center_xy with size size_xy."""
    return abs(p[0] - center_xy[0]) <= size_xy[0] / 2 and abs(p[1] - center_xy[1]) <= size_xy[1] / 2
