"""A recovery stage: when nothing in a bin that is not empty could be picked, press its highest thing over.

What is left then is mostly a part standing on its edge or leaning on a wall: no face the cup can seal
on, or no approach that clears the wall. Pressing straight down on its highest point tips it flat, as an
operator would with a finger. Everything comes from the last look's depth against the empty bin's
(no truth): the pixels higher than the empty floor by ``min_height_m``, grouped into patches; the patch
with the highest point is pressed (:mod:`binpick.control.nudge`), the next recovery takes the next one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.control.nudge import NudgeConfig, execute_nudge, press_point
from binpick.geometry.depth import xyz_image
from binpick.geometry.transforms import transform_points
from binpick.perception.empty_bin import bin_mask
from binpick.pipeline.stages import StageContext

__all__ = ["DepthNudge", "raised_patches"]


def raised_patches(depth_m: np.ndarray, empty_m: np.ndarray, mask: np.ndarray, min_height_m: float,
                   min_area_m2: float, fx_fy: float) -> list[np.ndarray]:
    """Pixel masks of the connected patches inside ``mask`` that lie more than ``min_height_m`` nearer the
    camera than the empty bin (both ``(H, W)`` depth, metres; 0 or NaN unknown), each at least
    ``min_area_m2`` as seen (a pixel at depth z covers z² / (fx·fy), ``fx_fy`` = fx·fy in px²), largest
    first."""
    d = np.nan_to_num(np.asarray(depth_m, np.float64))
    e = np.nan_to_num(np.asarray(empty_m, np.float64))
    near = (mask & (d > 0) & (e > 0) & (e - d > min_height_m)).astype(np.uint8)
    near = cv2.morphologyEx(near, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, _, _ = cv2.connectedComponentsWithStats(near, connectivity=8)
    areas = np.bincount(labels.ravel(), weights=(d * d).ravel() / fx_fy, minlength=n)
    return [labels == k for k in sorted(range(1, n), key=lambda k: -areas[k]) if areas[k] >= min_area_m2]


@dataclass(frozen=True, eq=False)
class DepthNudge:
    """Recover stage: press over the highest patch standing above the empty bin.

    Attributes:
        empty_m: per camera, the empty bin's depth from the same pose.
        bin: the bin (its inside, less the press's side margin, is where a press may go).
        nudge: the press's stroke and speeds.
        min_height_m: a pixel this far above the empty floor is something.
        min_patch_m2: a smaller patch is not pressed (screws, nuts and clips are left alone).
    """

    empty_m: Mapping[str, np.ndarray]
    bin: BinRegion
    nudge: NudgeConfig = field(default_factory=NudgeConfig)
    min_height_m: float = 0.02
    min_patch_m2: float = 4.0e-4
    name: str = "depth_nudge"
    _pressed: list = field(default_factory=list, repr=False)  # presses so far (base frame), the next goes elsewhere

    def recover(self, frames: Sequence[Frame], ctx: StageContext) -> str | None:
        cell = ctx.need_cell(self.name)
        for frame in frames:
            empty = self.empty_m.get(frame.camera)
            if frame.depth_m is None or empty is None or np.shape(empty) != np.shape(frame.depth_m):
                continue
            intr = depth_intrinsics(frame)
            mask = bin_mask(intr, frame.T_base_camera, self.bin, 0.0, self.bin.floor_z_m)
            xyz = xyz_image(frame.depth_m, intr)
            tops = []
            for patch in raised_patches(frame.depth_m, empty, mask, self.min_height_m, self.min_patch_m2,
                                        intr.fx * intr.fy):
                pts = transform_points(frame.T_base_camera, xyz[patch & np.isfinite(xyz).all(axis=2)])
                if len(pts):
                    tops.append(pts)
            tops.sort(key=lambda p: -float(p[:, 2].max()))
            for pts in tops:  # highest first; a spot pressed before comes last
                if any(float(np.linalg.norm(pts[np.argmax(pts[:, 2])][:2] - q[:2])) < 0.02 for q in self._pressed):
                    continue
                point = press_point(cell, pts, self.nudge)
                if point is None:
                    continue
                self._pressed.append(point)
                if execute_nudge(cell, point, self.nudge):
                    return f"pressed at {np.round(point * 1000).astype(int).tolist()} mm (base frame)"
        self._pressed.clear()  # every patch was pressed once: the next recovery may press them again
        return None
