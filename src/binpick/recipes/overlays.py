"""Pictures of what the two networks see, for the report: the CFN's fix and the U-Net's mask."""

from __future__ import annotations

import cv2
import numpy as np

from binpick.control.two_level import TwoLevelController

__all__ = ["two_level_overlays"]


def two_level_overlays(controller: TwoLevelController) -> dict[str, np.ndarray]:
    """Overhead image with the first-level fix; wrist_left image with the segmentation, from above the fix.

    Moves the robot (home → above the fix → home); call it before picking.
    """
    cell = controller.cell
    cell.home()
    frame = cell.capture("overhead")
    mn = controller.locate(frame.rgb)
    u, v = mn[0] * frame.rgb.shape[1] - 0.5, mn[1] * frame.rgb.shape[0] - 0.5
    overhead = frame.rgb.copy()
    cv2.drawMarker(overhead, (int(round(u)), int(round(v))), (255, 0, 0), cv2.MARKER_CROSS, 28, 3)
    out = {"first_level_fix": overhead}
    fix = controller.first_level()
    if fix is not None and controller.move_above(np.r_[fix.point_base_m[:2], controller.cfg.plane_z_m]):
        wrist = cell.capture("wrist_left")
        prob = controller.segment(wrist.rgb)
        tint = wrist.rgb.copy()
        tint[prob > 0.5] = (0.5 * tint[prob > 0.5] + [0, 127, 0]).astype(np.uint8)
        out["second_level_segmentation"] = tint
    cell.home()
    return out
