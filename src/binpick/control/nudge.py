"""Nudging: press a blocking part over so that the parts under it become pickable.

A part standing on its edge or leaning on a wall has no upright suction site
and often covers others. Pressing straight down on its highest reachable
point with the cup tips it flat, as an operator would with a finger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell
from binpick.errors import CellError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T



@dataclass(frozen=True)
class NudgeConfig:
    above_m: float = 0.08  # start this far above the press point
    press_depth_m: float = 0.04  # push this far below the part's highest point
    speed_m_s: float = 0.15
    side_margin_m: float = 0.02
    settle_s: float = 0.6
    transit_z_m: float = 0.26


def press_point(cell: Cell, part_points_world: np.ndarray, cfg: NudgeConfig) -> np.ndarray | None:
    """The highest point of the part where the whole press stroke stays in the workspace,
    with ``side_margin_m`` to spare all round: a part that gives way can push the cup aside."""
    order = np.argsort(-part_points_world[:, 2])
    m = cfg.side_margin_m
    ring = np.array([[m, 0, 0], [-m, 0, 0], [0, m, 0], [0, -m, 0], [0, 0, 0]])
    for i in order[:400]:
        p = part_points_world[i]
        stroke = np.vstack([p + [0, 0, cfg.above_m] + ring, p - [0, 0, cfg.press_depth_m] + ring])
        if cell.workspace.violation(stroke) is None:
            return p
    return None


def execute_nudge(cell: Cell, point_world: np.ndarray, cfg: NudgeConfig) -> bool:
    """Press down on ``point_world`` and come back up; False when a move was refused."""
    try:
        T = cell.tool_pose()
        if T[2, 3] < cfg.transit_z_m - 0.005:
            T[2, 3] = cfg.transit_z_m
            cell.move_tool(T, cfg.speed_m_s * 2)
        cell.move_tool(make_T(R_TOOL_DOWN, np.r_[point_world[:2], max(cfg.transit_z_m, point_world[2] + cfg.above_m)]))
        cell.move_tool(make_T(R_TOOL_DOWN, point_world + [0, 0, cfg.above_m]), cfg.speed_m_s * 2)
        cell.move_tool(make_T(R_TOOL_DOWN, point_world - [0, 0, cfg.press_depth_m]), cfg.speed_m_s)
        cell.move_tool(make_T(R_TOOL_DOWN, np.r_[point_world[:2], cfg.transit_z_m]), cfg.speed_m_s * 2)
        cell.wait(cfg.settle_s)
        return True
    except CellError:
        try:
            cell.home()
        except CellError:
            pass
        return False
