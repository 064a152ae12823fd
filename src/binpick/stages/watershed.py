"""Seed 002's perception as a perceive stage: U-Net classes → watershed instances → pick points from depth.

The overhead RGB-D frame is cropped to the bin, classified per pixel (background,
each part class's surface, its border band), split into instances by the distance
transform and a watershed, and each instance gets a pick point and a surface
normal from the depth (:func:`binpick.perception.pick_points.pick_targets`).
Candidates come highest first; the approach is along the face's normal, or
straight down (the paper's 2D planar grasp) when configured or when the normal is
steeper than ``max_tilt_deg``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame
from binpick.errors import ConfigError
from binpick.perception.bin_roi import Roi, bin_roi_px, crop_padded
from binpick.perception.networks import Classify
from binpick.perception.pick_points import PickPointConfig, PickTarget, pick_targets
from binpick.perception.watershed_instances import WatershedConfig
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext

__all__ = ["WatershedTargets", "bin_geometry"]

UP = np.array([0.0, 0.0, 1.0])


def bin_geometry(region: BinRegion) -> dict[str, object]:
    """The keyword arguments of :func:`binpick.perception.bin_roi.bin_roi_px` for a bin region."""
    return {"center_xy_m": region.center_xy_m, "inner_size_m": region.inner_size_m, "floor_z_m": region.floor_z_m,
            "rim_z_m": region.rim_z_m}


@dataclass(frozen=True, eq=False)
class WatershedTargets:
    """Perceive stage of seed 002 on an RGB-D frame of the bin.

    Attributes:
        classify: the U-Net (the bin crop's RGB → class ids).
        class_names: the part class of each object class id 1..K.
        bin: the bin region (the crop); None: the whole image (perception on files).
        watershed, points: instance and pick-point settings.
        approach: ``"normal"`` (along the face's normal) or ``"down"`` (the paper's).
        max_tilt_deg: a steeper normal is not trusted: straight down instead.
    """

    classify: Classify
    class_names: tuple[str, ...]
    bin: BinRegion | None
    watershed: WatershedConfig
    points: PickPointConfig
    approach: Literal["down", "normal"] = "normal"
    max_tilt_deg: float = 50.0
    name: str = "watershed_targets"

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        frame = frames[0]
        if frame.depth_m is None:
            raise ConfigError(f"stage {self.name} needs a camera with depth (an RGB-D camera); {frame.camera!r} "
                              "gives none")
        if self.bin is None:  # image files: the whole image
            roi = Roi(0, 0, frame.rgb.shape[1], frame.rgb.shape[0])
        else:
            roi = bin_roi_px(frame.intrinsics, frame.T_base_camera, **bin_geometry(self.bin))
        class_map = self.classify(crop_padded(frame.rgb, roi))
        _, targets = pick_targets(class_map, frame.depth_m, frame.intrinsics, frame.T_base_camera, roi,
                                  len(self.class_names), self.watershed, self.points)
        return [self._candidate(t, frame, roi) for t in targets]

    def _candidate(self, t: PickTarget, frame: Frame, roi) -> Candidate:
        n = t.normal_base
        if self.approach == "down" or n is None or n[2] < np.cos(np.radians(self.max_tilt_deg)):
            n = UP
        name = self.class_names[t.class_id - 1] if 1 <= t.class_id <= len(self.class_names) else None
        box = np.asarray(t.instance.bbox_xywh, float) + np.array([roi.x, roi.y, 0.0, 0.0])
        return Candidate.suction(t.point_base_m, n, self.name, class_name=name, camera=frame.camera,
                                 box_xywh=box, extras={"target": t, "roi": roi, "class_id": t.class_id,
                                                    "frame_intrinsics": frame.intrinsics,
                                                    "T_base_camera": frame.T_base_camera})
