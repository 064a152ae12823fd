"""Class-agnostic instances from a depth image: surfaces split at depth jumps and creases, the support
(the bin floor or the table) taken away, and which surface lies on which.

No training: a part is any surface patch bounded by a depth discontinuity or a crease, that does not lie
in the support plane and faces the camera enough to be approached. Holes (0 or NaN, what real sensors
lose at edges and on dark or steep surfaces) bound segments too; they never become points.

Frames and units: camera frame (OpenCV: x right, y down, z forward), metres; pixels of the depth image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.errors import ConfigError, ImageError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.depth import normal_image, xyz_image
from binpick.geometry.plane_fit import fit_plane

__all__ = ["DepthSegmentConfig", "DepthSegment", "Plane", "fit_support_plane", "segment_depth", "covered_by"]


@dataclass(frozen=True)
class DepthSegmentConfig:
    """How a depth image is cut into surfaces (metres, pixels, degrees at the edges of the API only).

    Attributes:
        smooth_sigma_px: Gaussian smoothing of the points before normals (over valid pixels only).
        normal_step_px: the normals' central-difference step.
        edge_jump_rel: neighbours whose depths differ by more than this share of the depth are on two
            surfaces (0.01: 10 mm at 1 m; the scale comes from each pixel's own depth).
        edge_jump_min_m: ... and by at least this much.
        crease_deg: neighbouring normals further apart than this are on two faces.
        min_area_m2: a smaller segment is noise (the area is measured on the surface: pixels × footprint).
        support_tolerance_m: a segment whose pixels lie this close to the support plane is the support.
        empty_tolerance_m: with an empty-bin reference, a pixel whose smoothed depth lies this close to the
            reference's is the support, and where the reference knows the floor it alone decides; None: the
            support tolerance against the raw depth, and the plane as well.
        max_tilt_deg: a segment whose normal is further than this from the support's normal is a wall or
            a part's side: not a suction face.
        ransac_iterations, ransac_seed: the support plane's fit.
        speckle_hole_px: a hole of at most this many pixels (8-connected) is sensor speckle inside a
            surface, not an edge: it is filled from its neighbours for the normals and the edges, and stays
            out of every segment's mask (no pick point lands on it).
    """

    smooth_sigma_px: float = 1.5
    normal_step_px: int = 1
    edge_jump_rel: float = 0.008
    edge_jump_min_m: float = 0.004
    crease_deg: float = 30.0
    min_area_m2: float = 2.0e-4
    support_tolerance_m: float = 0.006
    empty_tolerance_m: float | None = None
    max_tilt_deg: float = 65.0
    ransac_iterations: int = 200
    ransac_seed: int = 0
    speckle_hole_px: int = 4

    def __post_init__(self) -> None:
        if not (self.edge_jump_rel > 0 and self.edge_jump_min_m > 0 and 0 < self.crease_deg < 90
                and self.min_area_m2 > 0 and self.support_tolerance_m > 0 and 0 < self.max_tilt_deg <= 90
                and (self.empty_tolerance_m is None or self.empty_tolerance_m > 0)
                and self.normal_step_px >= 1 and self.ransac_iterations >= 1 and self.speckle_hole_px >= 0):
            raise ConfigError(f"depth segments: thresholds must be positive (crease_deg and max_tilt_deg in "
                              f"0..90, normal_step_px >= 1); got {self}")


@dataclass(frozen=True)
class Plane:
    """``n · X = d`` with unit ``normal`` pointing towards the camera (camera frame, metres)."""

    normal: np.ndarray
    d_m: float

    def distance_m(self, xyz: np.ndarray) -> np.ndarray:
        """Signed height of ``(..., 3)`` points above the plane (towards the camera positive)."""
        return np.asarray(xyz, float) @ self.normal - self.d_m


@dataclass(frozen=True, eq=False)
class DepthSegment:
    """One surface.

    Attributes:
        label: its id in the label image (1..).
        mask: ``(H, W)`` bool, its pixels.
        area_m2: its area on the surface.
        centroid_camera_m: ``(3,)`` mean point.
        normal_camera: ``(3,)`` mean unit normal, towards the camera.
        height_m: its highest point's height above the support plane (95th percentile).
        tilt_rad: angle between its normal and the support's.
        box_px: ``(row0, row1, col0, col1)``, the half-open pixel box that holds the mask.
    """

    label: int
    mask: np.ndarray
    area_m2: float
    centroid_camera_m: np.ndarray
    normal_camera: np.ndarray
    height_m: float
    tilt_rad: float
    box_px: tuple[int, int, int, int] = (0, 0, 0, 0)


def fit_support_plane(xyz: np.ndarray, valid: np.ndarray, cfg: DepthSegmentConfig) -> Plane | None:
    """The plane holding the most points within ``support_tolerance_m`` (RANSAC over a sample of the valid
    points; the bin floor or the table), refined by least squares; None with fewer than 50 points."""
    pts = xyz[valid].astype(np.float64)
    if len(pts) < 50:
        return None
    rng = np.random.default_rng(cfg.ransac_seed)
    sample = pts[rng.choice(len(pts), size=min(len(pts), 4000), replace=False)]
    fit = fit_plane(sample, rng, cfg.ransac_iterations, cfg.support_tolerance_m, min_points=3)
    return None if fit is None else Plane(fit.normal, float(fit.normal @ fit.point))


def plane_depth(plane: Plane, intr: CameraIntrinsics) -> np.ndarray:
    """``(H, W)`` planar depth (metres) at which every pixel's ray meets ``plane`` (camera frame); 0 where the
    ray runs parallel to it or meets it behind the camera."""
    rays = xyz_image(np.ones((intr.height, intr.width)), intr).astype(np.float64)  # (x, y, 1) per pixel
    along = rays @ plane.normal
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(np.abs(along) > 1e-9, plane.d_m / along, 0.0)
    return np.where(np.isfinite(z) & (z > 0), z, 0.0)


def completed_reference(empty_m: np.ndarray, intr: CameraIntrinsics, plane: Plane | None) -> np.ndarray:
    """The empty bin's depth with its holes (0 or NaN: a dark floor, a shadow) filled from its support
    ``plane`` (the floor fitted to the reference's own points): with only the known pixels, a thin part
    over a reference hole would be judged against the plane's coarse tolerance and fall apart in speckle.
    Without a plane the reference comes back as it is."""
    empty = np.nan_to_num(np.asarray(empty_m, np.float64), nan=0.0)
    if plane is None:
        return empty
    return np.where(empty > 0, empty, plane_depth(plane, intr))


def _fill_speckle(depth_m: np.ndarray, max_px: int) -> np.ndarray:
    """``depth_m`` with each hole of at most ``max_px`` pixels filled by the mean of its valid 5×5
    neighbours (holes: 0 or NaN); bigger holes stay."""
    holes = ~(np.isfinite(depth_m) & (depth_m > 0))
    if max_px <= 0 or not holes.any():
        return depth_m
    _, lab, stats, _ = cv2.connectedComponentsWithStats(holes.astype(np.uint8), connectivity=8)
    small = holes & (stats[lab, cv2.CC_STAT_AREA] <= max_px)
    if not small.any():
        return depth_m
    d = np.where(holes, 0.0, depth_m).astype(np.float32)
    w = (~holes).astype(np.float32)
    total = cv2.boxFilter(d, -1, (5, 5), normalize=False)
    count = cv2.boxFilter(w, -1, (5, 5), normalize=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        fill = total / count
    return np.where(small & (count > 0), fill, depth_m)


def _edge_aware_depth(depth_m: np.ndarray, measured: np.ndarray, cfg: DepthSegmentConfig) -> np.ndarray:
    """``depth_m`` smoothed within surfaces only (a bilateral filter whose range is the jump threshold at the
    scene's depth), so that normals do not bend over a depth edge; holes stay NaN."""
    if cfg.smooth_sigma_px <= 0 or not measured.any():
        return np.where(measured, depth_m, np.nan)
    z = float(np.median(depth_m[measured]))
    sigma_z = max(cfg.edge_jump_min_m, cfg.edge_jump_rel * z) / 2
    d = np.where(measured, depth_m, 0.0).astype(np.float32)
    radius = max(1, int(math.ceil(2 * cfg.smooth_sigma_px)))
    out = cv2.bilateralFilter(d, 2 * radius + 1, sigma_z, cfg.smooth_sigma_px)
    return np.where(measured, out, np.nan)


def _jumps(z: np.ndarray, valid: np.ndarray, cfg: DepthSegmentConfig) -> np.ndarray:
    """``(H, W)`` bool: pixels whose 3×3 neighbourhood spans a depth jump (relative to their depth)."""
    k = np.ones((3, 3), np.uint8)
    zf = z.astype(np.float32)
    zmax = cv2.dilate(np.where(valid, zf, -np.inf).astype(np.float32), k)
    zmin = cv2.erode(np.where(valid, zf, np.inf).astype(np.float32), k)
    thr = np.maximum(cfg.edge_jump_min_m, cfg.edge_jump_rel * np.where(valid, z, 0.0))
    with np.errstate(invalid="ignore", over="ignore"):
        return valid & (zmax - zmin > thr)


def _edges(xyz: np.ndarray, normals: np.ndarray, valid: np.ndarray, cfg: DepthSegmentConfig) -> np.ndarray:
    """``(H, W)`` bool: pixels next to a depth jump, a crease or a hole (the band a normal's stencil
    reaches across a jump or a hole counts as the edge, not as a crease)."""
    s = cfg.normal_step_px
    band = np.ones((2 * s + 1, 2 * s + 1), np.uint8)
    jump = _jumps(xyz[..., 2], valid, cfg)
    broken = cv2.dilate((jump | ~valid).astype(np.uint8), band).astype(bool)
    cos_c = math.cos(math.radians(cfg.crease_deg))
    n = np.nan_to_num(normals, nan=0.0)
    crease = np.zeros_like(valid)
    dot_u = np.einsum("ijk,ijk->ij", n[:, s:], n[:, :-s])
    dot_v = np.einsum("ijk,ijk->ij", n[s:], n[:-s])
    crease[:, s:] |= (dot_u < cos_c) & (dot_u != 0)
    crease[s:] |= (dot_v < cos_c) & (dot_v != 0)
    far = ~cv2.dilate(broken.astype(np.uint8), band).astype(bool)
    return broken | (crease & far) | ~np.isfinite(normals).all(axis=2)


def _grow(labels: np.ndarray, z: np.ndarray, open_: np.ndarray, cfg: DepthSegmentConfig, steps: int) -> np.ndarray:
    """Labels grown back over the edge band they were cut from: an unlabelled ``open_`` pixel takes a
    4-neighbour's label when their depths differ by less than the jump threshold; ``steps`` rounds."""
    out = labels.copy()
    zz = np.where(np.isfinite(z), z, np.inf)
    thr = np.maximum(cfg.edge_jump_min_m, cfg.edge_jump_rel * np.nan_to_num(z))
    for _ in range(steps):
        changed = False
        for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            nb = np.roll(out, (dv, du), axis=(0, 1))
            nz = np.roll(zz, (dv, du), axis=(0, 1))
            with np.errstate(invalid="ignore"):
                take = (out == 0) & open_ & (nb > 0) & (np.abs(zz - nz) < thr)
            if dv:
                take[0 if dv > 0 else -1] = False
            else:
                take[:, 0 if du > 0 else -1] = False
            if take.any():
                out[take] = nb[take]
                changed = True
        if not changed:
            break
    return out


def segment_depth(depth_m: np.ndarray, intr: CameraIntrinsics, cfg: DepthSegmentConfig = DepthSegmentConfig(),
                  region: np.ndarray | None = None, empty_m: np.ndarray | None = None,
                  support: Plane | None = None, edges: np.ndarray | None = None,
                  ) -> tuple[np.ndarray, list[DepthSegment], Plane | None, np.ndarray]:
    """Cut a depth image into surfaces.

    Args:
        depth_m: ``(H, W)`` planar depth, metres; 0 or NaN are holes.
        intr: the depth image's intrinsics (its distortion is removed from the rays).
        cfg: thresholds.
        region: ``(H, W)`` bool, where to look (e.g. the bin's inside); None: everywhere.
        empty_m: ``(H, W)`` depth of the empty bin from the same camera pose, if there is one: a pixel
            this close to it is the support (else the support is the dominant plane); its holes are ignored.
        support: the support plane when it is known (e.g. fitted once to ``empty_m``); None: fitted here.
        edges: ``(H, W)`` bool, more boundaries to cut at (e.g. the colour image's edges: two parts side by
            side at one height show no depth step); None: depth and normals alone.

    Returns:
        ``(labels (H, W) int32, segments, support plane or None, xyz (H, W, 3) smoothed points)``; label 0
        is no segment (edges, holes, the support, walls, specks).
    """
    depth = np.asarray(depth_m, np.float64)
    if depth.ndim != 2:
        raise ImageError(f"depth must be an (H, W) image, got shape {depth.shape}")
    measured = np.isfinite(depth) & (depth > 0)
    filled = _fill_speckle(depth, cfg.speckle_hole_px)
    raw = xyz_image(filled, intr)
    valid = np.isfinite(raw).all(axis=2)
    xyz = xyz_image(_edge_aware_depth(filled, valid, cfg), intr)
    normals = normal_image(xyz, cfg.normal_step_px)
    look = valid if region is None else valid & np.asarray(region, bool)
    plane = support if support is not None else fit_support_plane(raw, look, cfg)
    open_ = look.copy()
    tol = np.maximum(cfg.support_tolerance_m, cfg.edge_jump_rel * np.nan_to_num(raw[..., 2]))  # noise grows with z
    known = np.zeros_like(look)
    etol = tol
    if empty_m is not None:
        empty = np.asarray(empty_m, np.float64)
        if empty.shape != depth.shape:
            raise ImageError(f"the empty-bin depth is {empty.shape} but the depth image {depth.shape}: take both "
                             "with the same camera at the same resolution")
        known = np.isfinite(empty) & (empty > 0)
        if cfg.empty_tolerance_m is None:
            open_ &= ~(known & (np.abs(np.nan_to_num(depth) - np.where(known, empty, 0.0)) < tol))
        else:  # the smoothed depth against the reference: thin parts stand out of the sensor's noise
            etol = np.full_like(tol, cfg.empty_tolerance_m)
            open_ &= ~(known & (np.abs(np.nan_to_num(xyz[..., 2]) - np.where(known, empty, 0.0)) < etol))
    if plane is not None:  # where the reference knows the floor, it decides (and its tolerance)
        near = np.abs(plane.distance_m(np.nan_to_num(raw))) < tol
        open_ &= ~(near & ~known) if cfg.empty_tolerance_m is not None else ~near
    seeds = open_ & ~_edges(xyz, normals, valid, cfg)
    if edges is not None:
        seeds &= ~np.asarray(edges, bool)
    n_labels, labels, stats, _ = cv2.connectedComponentsWithStats(seeds.astype(np.uint8), connectivity=4)
    labels = _grow(labels.astype(np.int32), raw[..., 2], open_ & measured, cfg, 2 * cfg.normal_step_px + 1)
    labels[~measured] = 0  # filled speckle joins its surface but is no part of it
    up = plane.normal if plane is not None else np.array([0.0, 0.0, -1.0])
    footprint = (np.where(valid, depth, 0.0) / intr.fx) * (np.where(valid, depth, 0.0) / intr.fy)
    segments: list[DepthSegment] = []
    cos_max = math.cos(math.radians(cfg.max_tilt_deg))
    areas = np.bincount(labels.ravel(), weights=footprint.ravel(), minlength=n_labels)
    small = areas < cfg.min_area_m2
    small[0] = True
    labels[small[labels]] = 0  # specks, in one pass
    grow = 2 * cfg.normal_step_px + 1
    h, w = labels.shape
    for lab in np.flatnonzero(~small):
        x, y, bw, bh = (int(v) for v in stats[lab, :4])
        box = (max(y - grow, 0), min(y + bh + grow, h), max(x - grow, 0), min(x + bw + grow, w))
        win = (slice(box[0], box[1]), slice(box[2], box[3]))
        m_win = labels[win] == lab
        nrm = np.nanmean(normals[win][m_win & seeds[win]], axis=0)
        nn = float(np.linalg.norm(nrm))
        pts = xyz[win][m_win].astype(np.float64)
        drop = nn < 1e-6 or not np.all(np.isfinite(pts.mean(axis=0)))
        cos_t = float(np.clip(float(nrm @ up) / max(nn, 1e-12), -1.0, 1.0))
        drop = drop or cos_t < cos_max
        height = 0.0
        if not drop and plane is not None:
            heights = plane.distance_m(pts)
            drop = bool(np.median(heights) < 1.5 * float(np.median(etol[win][m_win])))  # support left by noise
            height = float(np.percentile(heights, 95))
        elif not drop:
            height = float(-pts[:, 2].min())
        if drop:
            labels[win][m_win] = 0
            continue
        mask = np.zeros((h, w), bool)
        mask[win] = m_win
        segments.append(DepthSegment(int(lab), mask, float(areas[lab]), pts.mean(axis=0), nrm / nn, height,
                                     math.acos(cos_t), box))
    return labels, segments, plane, xyz


def _box(mask: np.ndarray, pad: int) -> tuple[int, int, int, int]:
    rows, cols = np.any(mask, axis=1), np.any(mask, axis=0)
    r0, r1 = np.argmax(rows), len(rows) - np.argmax(rows[::-1])
    c0, c1 = np.argmax(cols), len(cols) - np.argmax(cols[::-1])
    return max(r0 - pad, 0), r1 + pad, max(c0 - pad, 0), c1 + pad


def _padded(box: tuple[int, int, int, int], pad: int) -> tuple[int, int, int, int]:
    return max(box[0] - pad, 0), box[1] + pad, max(box[2] - pad, 0), box[3] + pad


def covered_by(labels: np.ndarray, segments: list[DepthSegment], xyz: np.ndarray, band_px: int = 3,
               min_step_m: float = 0.004) -> dict[int, list[int]]:
    """Which segments lie on which: label → labels of the segments that are nearer the camera than it
    along their common border (by more than ``min_step_m``, medians over a ``band_px`` band each side).
    A part another part lies on is covered."""
    out: dict[int, list[int]] = {s.label: [] for s in segments}
    pad = 2 * band_px + 2
    boxes = {s.label: _padded(s.box_px, pad) if s.box_px[1] > s.box_px[0] else _box(s.mask, pad) for s in segments}
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band_px + 1, 2 * band_px + 1))
    z = xyz[..., 2]
    for i, a in enumerate(segments):
        for b in segments[i + 1:]:
            ra, rb = boxes[a.label], boxes[b.label]
            r0, r1, c0, c1 = max(ra[0], rb[0]), min(ra[1], rb[1]), max(ra[2], rb[2]), min(ra[3], rb[3])
            if r0 >= r1 or c0 >= c1:
                continue
            ma, mb = a.mask[r0:r1, c0:c1], b.mask[r0:r1, c0:c1]
            near_a = cv2.dilate(mb.astype(np.uint8), k).astype(bool) & ma  # a's pixels next to b
            near_b = cv2.dilate(ma.astype(np.uint8), k).astype(bool) & mb
            if np.count_nonzero(near_a) < 3 or np.count_nonzero(near_b) < 3:
                continue
            zw = z[r0:r1, c0:c1]
            step = float(np.nanmedian(zw[near_a]) - np.nanmedian(zw[near_b]))  # > 0: b is nearer the camera
            if step > min_step_m:
                out[a.label].append(b.label)
            elif step < -min_step_m:
                out[b.label].append(a.label)
    return out
