"""A perceive stage that needs no training for a parallel-jaw gripper: grasps across depth segments.

The overhead frame is cut into class-agnostic surfaces exactly as for suction
(:meth:`~binpick.stages.depth_suction.DepthSuction.scene`); each surface's points, with the whole scene
for the fingers' room, give its jaw grasps (:mod:`binpick.perception.jaw_sites`). Candidates come
uncovered first, then highest, then narrowest opening (the most room each side).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Frame
from binpick.geometry.transforms import transform_points
from binpick.perception.jaw_sites import JawSiteConfig, jaw_sites
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext
from binpick.stages.depth_suction import HEIGHT_BAND_M, DepthSuction

__all__ = ["DepthJaw"]

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class DepthJaw:
    """Perceive stage: depth segments → straight-down jaw grasp candidates.

    Attributes:
        segmenter: the depth segmentation (its seal settings are unused here).
        floor_z_m: the bin floor's height (the finger tips stop above it).
        max_opening_m, finger_width_m, finger_thickness_m: the gripper.
        sites: the grasp's tests.
    """

    segmenter: DepthSuction
    floor_z_m: float
    max_opening_m: float
    finger_width_m: float
    finger_thickness_m: float
    sites: JawSiteConfig = field(default_factory=JawSiteConfig)
    name: str = "depth_jaw"

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        frame = frames[0]
        sc = self.segmenter.scene(frame)
        T = frame.T_base_camera
        valid = np.isfinite(sc.xyz).all(axis=2)
        scene = sc.points_base_m(T)
        scored = []
        for seg in sc.segments:
            part = transform_points(T, sc.xyz[seg.mask & valid].astype(np.float64))
            for site in jaw_sites(part, scene, self.floor_z_m, self.max_opening_m, self.finger_width_m,
                                  self.finger_thickness_m, self.sites):
                height = float(site.point_base_m[2])
                scored.append((bool(sc.covered[seg.label]), -round(height / HEIGHT_BAND_M), site.opening_m, site, seg))
        scored.sort(key=lambda s: s[:3])
        ctx.metric(self.name, segments=len(sc.segments), sites=len(scored))
        return [Candidate(site.point_base_m, DOWN, "jaw", self.name, score=1.0 - site.opening_m / self.max_opening_m,
                          camera=frame.camera, mask=sc.mask(seg), closing_base=site.closing_base,
                          extras={"covered": cov, "segment": seg.label, "width_m": site.width_m,
                                  "opening_m": site.opening_m, "height_m": seg.height_m})
                for cov, _h, _o, site, seg in scored]
