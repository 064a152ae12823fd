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

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.control.nudge import NudgeConfig, execute_nudge, press_point
from binpick.geometry.depth import xyz_image
from binpick.geometry.transforms import transform_points
from binpick.perception.empty_bin import bin_mask, raised_patches
from binpick.pipeline.stages import StageContext

__all__ = ["DepthNudge"]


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
            for patch, _area in raised_patches(frame.depth_m, empty, mask, self.min_height_m, intr.fx * intr.fy,
                                               self.min_patch_m2):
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
