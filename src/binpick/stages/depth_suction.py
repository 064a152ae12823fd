"""A perceive stage that needs no training: suction sites on class-agnostic depth segments.

The overhead RGB-D frame's depth is cut into surfaces (:mod:`binpick.perception.depth_segments`), the
support (the empty bin's depth where a reference exists, else the dominant plane) taken away, and each
surface gets its best sealing sites (:mod:`binpick.perception.suction_seal`). Candidates come uncovered
first (a part another part lies on is not first), then highest, then by seal score. Runs on files too
(no bin: the whole image; no pose: the camera frame is the base frame).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.errors import ConfigError
from binpick.perception.depth_segments import DepthSegmentConfig, covered_by, segment_depth
from binpick.perception.empty_bin import bin_mask
from binpick.perception.suction_seal import SealConfig, suction_sites
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext

__all__ = ["DepthSuction", "HEIGHT_BAND_M"]

HEIGHT_BAND_M = 0.01  # heights within a band are ties, broken by the seal score


@dataclass(frozen=True, eq=False)
class DepthSuction:
    """Perceive stage: depth segments → suction candidates.

    Attributes:
        segments, seal: the segmentation's and the seal's settings.
        bin: where to look (its inside, less the cup's radius), None: the whole image.
        empty_m: per camera, the empty bin's depth from the same pose (the support), if onboarded.
    """

    segments: DepthSegmentConfig = DepthSegmentConfig()
    seal: SealConfig = SealConfig()
    bin: BinRegion | None = None
    empty_m: Mapping[str, np.ndarray] | None = None
    name: str = "depth_suction"

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        frame = frames[0]
        if frame.depth_m is None:
            raise ConfigError(f"stage {self.name} needs a depth image; camera {frame.camera!r} gives none "
                              "(give it depth images, or use an RGB-D camera)")
        intr = depth_intrinsics(frame)
        region = None if self.bin is None else bin_mask(intr, frame.T_base_camera, self.bin,
                                                        -self.seal.cup_radius_m, self.bin.floor_z_m)
        empty = (self.empty_m or {}).get(frame.camera)
        labels, segments, _plane, xyz = segment_depth(frame.depth_m, intr, self.segments, region, empty)
        covered = covered_by(labels, segments, xyz)
        R, t = frame.T_base_camera[:3, :3], frame.T_base_camera[:3, 3]
        scored = []
        for seg in segments:
            for site in suction_sites(xyz, labels, seg.label, intr, self.seal):
                p = R @ site.point_camera_m + t
                n = R @ site.normal_camera
                height = float(p[2]) if self.bin is not None else seg.height_m
                scored.append((bool(covered[seg.label]), -round(height / HEIGHT_BAND_M), -site.score, p, n, site, seg))
        scored.sort(key=lambda s: s[:3])
        ctx.metric(self.name, segments=len(segments), sites=len(scored))
        return [Candidate.suction(p, n, self.name, score=site.score, camera=frame.camera, mask=seg.mask,
                                  extras={"uv_px": site.uv_px, "point_camera_m": site.point_camera_m,
                                          "normal_camera": site.normal_camera, "covered": cov,
                                          "height_m": seg.height_m, "segment": seg.label,
                                          "ring_share": site.ring_share, "ring_rms_m": site.rms_m})
                for cov, _h, _s, p, n, site, seg in scored]
