"""Pictures of what the two networks see, for the report: the CFN's fix and the U-Net's mask."""

from __future__ import annotations

import cv2
import numpy as np

from binpick.cell.interface import Cell
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.stages import StageContext
from binpick.recipes.two_level import TwoLevelStages

__all__ = ["two_level_overlays"]


def two_level_overlays(cell: Cell, stages: TwoLevelStages) -> dict[str, np.ndarray]:
    """Overhead image with the first-level fix; wrist_left image with the segmentation, from above the fix.

    Moves the robot (home → above the fix → home); call it before picking.
    """
    ctx = StageContext(cell, AvoidList(AvoidConfig()))
    cell.home()
    frame = cell.capture("overhead")
    mn = stages.first_level.locate(frame.rgb)
    u, v = mn[0] * frame.rgb.shape[1] - 0.5, mn[1] * frame.rgb.shape[0] - 0.5
    overhead = frame.rgb.copy()
    cv2.drawMarker(overhead, (int(round(u)), int(round(v))), (255, 0, 0), cv2.MARKER_CROSS, 28, 3)
    out = {"first_level_fix": overhead}
    stages.first_level.begin_cycle()
    found = list(stages.first_level.sense(ctx).candidates)
    if found and stages.stereo.move_above(found[0].point_base_m, ctx):
        wrist = cell.capture("wrist_left")
        prob = stages.stereo.segment(wrist.rgb)
        tint = wrist.rgb.copy()
        tint[prob > 0.5] = (0.5 * tint[prob > 0.5] + [0, 127, 0]).astype(np.uint8)
        out["second_level_segmentation"] = tint
    cell.home()
    return out
