"""A perceive stage that needs no training: suction sites on class-agnostic depth segments.

The overhead RGB-D frame's depth is cut into surfaces (:mod:`binpick.perception.depth_segments`), the
support (the empty bin's depth where a reference exists, else the dominant plane) taken away, and each
surface gets its best sealing sites (:mod:`binpick.perception.suction_seal`). Candidates come uncovered
first (a part another part lies on is not first), then highest (a part's height is its highest site's),
then by seal score. Runs on files too
(no bin: the whole image; no pose: the camera frame is the base frame).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.errors import ConfigError
from binpick.geometry.camera import crop_intrinsics, strided_intrinsics
from binpick.geometry.depth import xyz_image
from binpick.geometry.transforms import transform_points
from binpick.perception.depth_segments import (DepthSegmentConfig, Plane, completed_reference, covered_by,
                                               fit_support_plane, segment_depth)
from binpick.perception.empty_bin import bin_mask
from binpick.perception.suction_seal import SealConfig, SuctionSite, suction_sites
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext
from binpick.training.outcome_scorer import OutcomeScorer

__all__ = ["DepthSuction", "SegmentedScene", "HEIGHT_BAND_M", "SCENE_KEY", "SCENE_LABELS_KEY", "site_measures"]

HEIGHT_BAND_M = 0.01  # heights within a band are ties, broken by the seal score
SCENE_KEY = "scene_base_m"  # the candidates' extra holding every point of the worked window, base frame ...
SCENE_LABELS_KEY = "scene_labels"  # ... and each point's segment label (0: none)


@dataclass(frozen=True, eq=False)
class SegmentedScene:
    """A frame's bin cut into surfaces (:meth:`DepthSuction.scene`).

    Attributes:
        labels: ``(h, w)`` segment ids over the worked window (of the strided depth image).
        segments: the surfaces.
        xyz: ``(h, w, 3)`` smoothed camera-frame points of the window, metres (NaN at holes).
        intr: the window's intrinsics.
        box: ``(row0, row1, col0, col1)``, the window in the strided image.
        stride_px: the stride; ``depth_shape`` the strided image's shape, ``full_shape`` the depth image's.
        covered: per segment label, the labels of the segments lying on it.
    """

    labels: np.ndarray
    segments: list
    xyz: np.ndarray
    intr: object
    box: tuple[int, int, int, int]
    stride_px: int
    depth_shape: tuple[int, ...]
    full_shape: tuple[int, ...]
    covered: dict

    def mask(self, segment) -> np.ndarray:
        """``segment``'s pixels in the full depth image."""
        return _pasted(segment.mask, self.box, self.depth_shape, self.stride_px, self.full_shape)

    def points_base_m(self, T_base_camera: np.ndarray) -> np.ndarray:
        """``(N, 3)`` every measured point of the window, base frame."""
        valid = np.isfinite(self.xyz).all(axis=2)
        return transform_points(T_base_camera, self.xyz[valid].astype(np.float64))

    def point_labels(self) -> np.ndarray:
        """``(N,)`` the segment label of each of :meth:`points_base_m`'s points (0: none)."""
        return self.labels[np.isfinite(self.xyz).all(axis=2)]


@dataclass(frozen=True, eq=False)
class DepthSuction:
    """Perceive stage: depth segments → suction candidates.

    Attributes:
        segments, seal: the segmentation's and the seal's settings.
        bin: where to look (its inside, less the cup's radius), None: the whole image.
        empty_m: per camera, the empty bin's depth from the same pose (the support), if onboarded.
        stride_px: work on every ``stride_px``-th pixel of each row and column (2: a quarter of the pixels,
            about 2 mm apart at 1 m on the cell's overhead camera); every point is still a measured pixel.
        max_tilt_deg: a site whose normal is further than this from straight up (base frame) is no site
            (a steep face seals badly and its part slides off in the lift); 90: any.
        colour_edges: also cut surfaces at the colour image's edges (Canny), where the colour image is
            registered to the depth (same size): parts side by side at one height show no depth step.
        outcome_scorer: learnt from the cell's own attempts (:mod:`binpick.training.outcome_scorer`); a site
            whose chance of success it puts under ``demote_below`` goes after every other site of its
            covered/uncovered group. None: the order is the seal's alone.
    """

    segments: DepthSegmentConfig = DepthSegmentConfig()
    seal: SealConfig = SealConfig()
    bin: BinRegion | None = None
    empty_m: Mapping[str, np.ndarray] | None = None
    name: str = "depth_suction"
    stride_px: int = 1
    max_tilt_deg: float = 90.0
    colour_edges: bool = False
    outcome_scorer: OutcomeScorer | None = None
    demote_below: float = 0.5
    _supports: dict = field(default_factory=dict, repr=False)  # per camera and pose: the empty bin's plane

    def __post_init__(self) -> None:
        if not 0 < self.max_tilt_deg <= 90:
            raise ConfigError(f"depth_suction: max_tilt_deg must be in (0, 90], got {self.max_tilt_deg}")
        if not 0 <= self.demote_below <= 1:
            raise ConfigError(f"depth_suction: demote_below is a chance of success in [0, 1], got {self.demote_below}")
        if int(self.stride_px) != self.stride_px or self.stride_px < 1:
            raise ConfigError(f"depth_suction: stride_px must be a whole number >= 1 (1: every pixel), got "
                              f"{self.stride_px}")

    def _support(self, camera: str, empty: np.ndarray | None, intr, region: np.ndarray | None,
                 T_base_camera: np.ndarray) -> tuple[Plane | None, np.ndarray | None]:
        """The empty bin's floor plane and its depth with the holes filled from that plane, once per camera
        pose (None, None: no reference, the plane is fitted per frame)."""
        if empty is None:
            return None, None
        key = (camera, np.asarray(T_base_camera, float).round(6).tobytes(), intr)
        if key not in self._supports:
            xyz = xyz_image(np.asarray(empty, np.float64), intr)
            look = np.isfinite(xyz).all(axis=2) & (True if region is None else region)
            plane = fit_support_plane(xyz, look, self.segments)
            self._supports[key] = plane, completed_reference(empty, intr, plane)
        return self._supports[key]

    def scene(self, frame: Frame) -> SegmentedScene:
        """``frame``'s bin cut into class-agnostic surfaces (the work shared by every depth-only perceive
        stage): on every ``stride_px``-th pixel, within the bin's window, against the empty bin."""
        if frame.depth_m is None:
            raise ConfigError(f"stage {self.name} needs a depth image; camera {frame.camera!r} gives none "
                              "(give it depth images, or use an RGB-D camera)")
        full = np.asarray(frame.depth_m)
        st = max(1, int(self.stride_px))
        intr = strided_intrinsics(depth_intrinsics(frame), st)
        # Everything inside the walls, seen at the rim's height (a part's face near a wall lies further out in
        # the image than the floor under it); the walls themselves are too steep to be faces, and whether the
        # cup clears them is the seal's clearance test and the planner's.
        region = None if self.bin is None else bin_mask(intr, frame.T_base_camera, self.bin, 0.0, self.bin.rim_z_m)
        empty = (self.empty_m or {}).get(frame.camera)
        empty = None if empty is None else np.asarray(empty)[::st, ::st]
        support, empty = self._support(frame.camera, empty, intr, region, frame.T_base_camera)
        depth = full[::st, ::st]
        box = _window(region, depth, self.seal, intr)  # only the bin's pixels are worked on
        r0, r1, c0, c1 = box
        win = (slice(r0, r1), slice(c0, c1))
        edges = _colour_edges(frame.rgb, full.shape, st) if self.colour_edges else None
        labels, segments, _plane, xyz = segment_depth(
            depth[win], crop_intrinsics(intr, box), self.segments, None if region is None else region[win],
            None if empty is None else empty[win], support, None if edges is None else edges[win])
        return SegmentedScene(labels, segments, xyz, crop_intrinsics(intr, box), box, st, depth.shape, full.shape,
                              covered_by(labels, segments, xyz))

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        frame = frames[0]
        sc = self.scene(frame)
        labels, segments, xyz, intr, covered = sc.labels, sc.segments, sc.xyz, sc.intr, sc.covered
        st, r0, c0 = sc.stride_px, sc.box[0], sc.box[2]
        R, t = frame.T_base_camera[:3, :3], frame.T_base_camera[:3, 3]
        scored = []
        cos_max = float(np.cos(np.radians(self.max_tilt_deg)))
        for seg in segments:
            kept = []
            for site in suction_sites(xyz, labels, seg.label, intr, self.seal, seg.box_px):
                p = R @ site.point_camera_m + t
                n = R @ site.normal_camera
                if self.bin is not None and n[2] < cos_max:
                    continue
                kept.append((p, n, site))
            if not kept:
                continue
            # One height per part (its highest site, base frame): on a tilted face the site nearer the raised
            # edge is higher, but seals worse than the one in the middle, so within a part the seal decides.
            height = max(float(p[2]) for p, _n, _s in kept) if self.bin is not None else seg.height_m
            for p, n, site in kept:
                cov = bool(covered[seg.label])
                chance = None if self.outcome_scorer is None else self.outcome_scorer.probability(
                    site_measures(site, n, cov, seg.height_m))
                demoted = chance is not None and chance < self.demote_below
                scored.append((cov, demoted, -round(height / HEIGHT_BAND_M), -site.rank, p, n, site, seg, chance))
        scored.sort(key=lambda s: s[:4])
        ctx.metric(self.name, segments=len(segments), sites=len(scored))
        scene = sc.points_base_m(frame.T_base_camera) if scored else None  # one array, shared by the candidates
        scene_labels = sc.point_labels() if scored else None
        return [Candidate.suction(p, n, self.name, score=site.score, camera=frame.camera, mask=sc.mask(seg),
                                  extras={"uv_px": ((site.uv_px[0] + c0) * st, (site.uv_px[1] + r0) * st),
                                          "point_camera_m": site.point_camera_m,
                                          "normal_camera": site.normal_camera, "covered": cov,
                                          "height_m": seg.height_m, "segment": seg.label,
                                          "ring_share": site.ring_share, "ring_rms_m": site.rms_m,
                                          **({} if chance is None else {"p_success": chance}),
                                          SCENE_KEY: scene, SCENE_LABELS_KEY: scene_labels})
                for cov, _d, _h, _s, p, n, site, seg, chance in scored]


def site_measures(site: SuctionSite, normal_base: np.ndarray, covered: bool, height_m: float) -> dict[str, float]:
    """A suction site's measures under :data:`binpick.training.outcome_scorer.FEATURES`' names (the same
    values its candidate carries, so logged attempts and live sites are scored alike)."""
    tilt = float(np.degrees(np.arccos(np.clip(float(normal_base[2]), -1.0, 1.0))))
    return {"score": float(site.score), "tilt_deg": tilt, "ring_share": float(site.ring_share),
            "ring_rms_m": float(site.rms_m), "covered": float(covered), "height_m": float(height_m)}


def _window(region: np.ndarray | None, depth_m: np.ndarray, seal: SealConfig, intr) -> tuple[int, int, int, int]:
    """``(row0, row1, col0, col1)``: the region's box, padded by the cup's clearance radius in pixels at the
    nearest depth inside it (what the seal and clearance tests read around a site), or the whole image."""
    h, w = depth_m.shape[:2]
    if region is None or not np.any(region):
        return 0, h, 0, w
    z = depth_m[region]
    z = z[np.isfinite(z) & (z > 0)]
    if not len(z):
        return 0, h, 0, w
    pad = int(np.ceil(max(seal.clearance_m, seal.cup_radius_m) * intr.fx / float(z.min()))) + 4
    rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
    return (max(int(rows[0]) - pad, 0), min(int(rows[-1]) + 1 + pad, h),
            max(int(cols[0]) - pad, 0), min(int(cols[-1]) + 1 + pad, w))


def _colour_edges(rgb: np.ndarray | None, depth_shape: tuple[int, ...], stride_px: int) -> np.ndarray | None:
    """Canny edges of the colour image where it is registered to the depth (the same size), thickened to
    two pixels and kept on the strided grid when any pixel of a stride block is an edge; None otherwise."""
    import cv2

    if rgb is None or np.shape(rgb)[:2] != tuple(depth_shape[:2]):
        return None
    grey = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
    grey = cv2.GaussianBlur(grey, (3, 3), 0)
    lo = max(10.0, 0.66 * float(np.median(grey)))  # the scale follows the image's brightness
    edge = cv2.dilate(cv2.Canny(grey, lo, 2 * lo), np.ones((2, 2), np.uint8))
    if stride_px > 1:
        edge = cv2.dilate(edge, np.ones((stride_px, stride_px), np.uint8), anchor=(0, 0))[::stride_px, ::stride_px]
    return edge > 0


def _pasted(mask: np.ndarray, box: tuple[int, int, int, int], shape: tuple[int, ...], stride_px: int,
            full_shape: tuple[int, ...]) -> np.ndarray:
    """A window's mask in the full image (of the strided image ``shape``, each kept pixel standing for the
    ``stride_px`` × ``stride_px`` block it starts)."""
    out = np.zeros(shape[:2], bool)
    out[box[0]:box[1], box[2]:box[3]] = mask
    if stride_px == 1:
        return out
    big = np.repeat(np.repeat(out, stride_px, axis=0), stride_px, axis=1)
    return big[:full_shape[0], :full_shape[1]]
