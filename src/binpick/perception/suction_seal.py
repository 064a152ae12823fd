"""Where a suction cup seals on a depth surface, scored from the depth alone (in the spirit of Dex-Net 3.0's
seal model: the ring of the cup's lip must lie on one plane, whole, with room for the cup and the rod).

For sample pixels on a segment, the lip's ring (the cup's radius at the pixel's depth) is read from the
point image; a site seals when the ring is complete (every ring point measured and on the same segment),
planar (its points within ``max_ring_rms_m`` of their plane) and clear (nothing within ``clearance_m``
of the axis rises above the lip by more than ``clearance_height_m``).

Frames and units: camera frame (OpenCV), metres; pixels of the depth image.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["SealConfig", "SuctionSite", "suction_sites"]


@dataclass(frozen=True)
class SealConfig:
    """The cup and the tests of a seal (metres).

    Attributes:
        cup_radius_m: the lip's radius.
        ring_points: points sampled on the lip's ring.
        min_ring_share: share of ring points that must be measured and on the segment.
        max_ring_rms_m: the ring's points' RMS distance from their plane for a full score.
        clearance_m: radius around the axis checked for obstacles (the cup's bellows and the rod).
        clearance_height_m: an obstacle rises this far above the lip's plane.
        stride_frac: sample pixels this share of the ring's radius apart.
        sites_per_segment: the best sites kept per segment, at least two cup radii apart.
        min_score: a site scoring this or less is no site.
        centre_scale_m: where set, the sites of a segment are ranked by their score times
            ``exp(-(d / centre_scale_m)²)``, ``d`` the site's distance from the segment's centroid (its
            measured points' mean): a cup far from a part's centre of mass holds it with a lever arm that
            breaks the seal in the lift. None: by the score alone. The score, and ``min_score``, stay the seal's.
    """

    cup_radius_m: float = 0.015
    ring_points: int = 24
    min_ring_share: float = 0.9
    max_ring_rms_m: float = 0.0015
    clearance_m: float = 0.024
    clearance_height_m: float = 0.008
    stride_frac: float = 0.5
    sites_per_segment: int = 2
    min_score: float = 0.05
    centre_scale_m: float | None = None

    def __post_init__(self) -> None:
        if self.centre_scale_m is not None and not self.centre_scale_m > 0:
            raise ConfigError(f"suction seal: centre_scale_m must be positive metres or None, got {self.centre_scale_m}")
        if not (self.cup_radius_m > 0 and self.ring_points >= 8 and 0 < self.min_ring_share <= 1
                and self.max_ring_rms_m > 0 and self.clearance_m >= self.cup_radius_m
                and self.clearance_height_m > 0 and self.stride_frac > 0 and self.sites_per_segment >= 1
                and 0 <= self.min_score < 1):
            raise ConfigError(f"suction seal: sizes must be positive, ring_points >= 8, clearance_m >= "
                              f"cup_radius_m, 0 < min_ring_share <= 1, 0 <= min_score < 1; got {self}")


@dataclass(frozen=True)
class SuctionSite:
    """A place to seal: ``uv_px`` on the depth image, ``point_camera_m`` and the lip plane's
    ``normal_camera`` (towards the camera), ``score`` in 0..1, the ring's ``ring_share`` and ``rms_m``,
    ``centre_m`` its distance from its segment's centroid, and ``rank``, what orders the sites of a segment
    (the score, or with ``SealConfig.centre_scale_m`` the score weighed by ``centre_m``)."""

    uv_px: tuple[float, float]
    point_camera_m: np.ndarray
    normal_camera: np.ndarray
    score: float
    ring_share: float
    rms_m: float
    centre_m: float = 0.0
    rank: float = 0.0


def _samples(mask: np.ndarray, stride_px: int, origin_px: tuple[int, int] = (0, 0)) -> np.ndarray:
    import cv2

    inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=max(1, stride_px // 2))
    if not inner.any():
        inner = mask.astype(np.uint8)
    v, u = np.nonzero(inner)
    keep = ((u + origin_px[0]) % stride_px == 0) & ((v + origin_px[1]) % stride_px == 0)
    if not keep.any():
        keep = np.zeros(len(u), bool)
        keep[len(u) // 2] = True
    return np.column_stack([u[keep], v[keep]])


def suction_sites(xyz: np.ndarray, labels: np.ndarray, label: int, intr: CameraIntrinsics,
                  cfg: SealConfig = SealConfig(), box_px: tuple[int, int, int, int] | None = None,
                  ) -> list[SuctionSite]:
    """The best sealing sites on segment ``label`` of ``labels`` (``(H, W)``), best first (at most
    ``cfg.sites_per_segment``); empty when none seals.

    Args:
        xyz: ``(H, W, 3)`` camera-frame points, NaN at holes.
        labels: ``(H, W)`` segment ids.
        label: the segment.
        intr: the depth image's intrinsics.
        cfg: the cup and the tests.
        box_px: ``(row0, row1, col0, col1)`` holding the segment, if known: the work stays within it plus
            the cup's reach (the same sites, faster).
    """
    if box_px is not None:
        r0, r1, c0, c1 = box_px
        z = xyz[r0:r1, c0:c1, 2][labels[r0:r1, c0:c1] == label]
        z = z[np.isfinite(z) & (z > 0)]
        if not len(z):
            return []
        pad = int(math.ceil(max(cfg.clearance_m, cfg.cup_radius_m) * intr.fx / float(z.min()))) + 2
        h, w = labels.shape
        r0, r1, c0, c1 = max(r0 - pad, 0), min(r1 + pad, h), max(c0 - pad, 0), min(c1 + pad, w)
        sites = _sites(xyz[r0:r1, c0:c1], labels[r0:r1, c0:c1], label, intr, cfg, (c0, r0))
        return [dataclasses.replace(s, uv_px=(s.uv_px[0] + c0, s.uv_px[1] + r0)) for s in sites]
    return _sites(xyz, labels, label, intr, cfg, (0, 0))


def _sites(xyz: np.ndarray, labels: np.ndarray, label: int, intr: CameraIntrinsics, cfg: SealConfig,
           origin_px: tuple[int, int]) -> list[SuctionSite]:
    """:func:`suction_sites` on a window whose pixel (0, 0) is the image's ``origin_px`` (u, v)."""
    mask = labels == label
    if not mask.any():
        return []
    h, w = labels.shape
    z_med = float(np.nanmedian(xyz[..., 2][mask]))
    if not math.isfinite(z_med) or z_med <= 0:
        return []
    r_px = cfg.cup_radius_m * intr.fx / z_med
    uv = _samples(mask, max(1, int(round(r_px * cfg.stride_frac))), origin_px)
    P = xyz[uv[:, 1], uv[:, 0]].astype(np.float64)
    ok = np.isfinite(P).all(axis=1)
    uv, P = uv[ok], P[ok]
    if len(uv) == 0:
        return []
    t = np.linspace(0.0, 2 * np.pi, cfg.ring_points, endpoint=False)
    r_each = cfg.cup_radius_m * intr.fx / P[:, 2]  # the ring's radius in pixels at each sample's depth
    ru = np.rint(uv[:, :1] + r_each[:, None] * np.cos(t)).astype(int)
    rv = np.rint(uv[:, 1:] + r_each[:, None] * np.sin(t)).astype(int)
    inside = (ru >= 0) & (ru < w) & (rv >= 0) & (rv < h)
    ru, rv = np.clip(ru, 0, w - 1), np.clip(rv, 0, h - 1)
    ring = xyz[rv, ru].astype(np.float64)  # (S, N, 3)
    on = inside & (labels[rv, ru] == label) & np.isfinite(ring).all(axis=2)
    share = on.mean(axis=1)
    cand = share >= cfg.min_ring_share
    if not cand.any():
        return []
    uv, P, ring, on, share = uv[cand], P[cand], ring[cand], on[cand], share[cand]
    ring0 = np.where(on[..., None], ring, np.nan)
    centre = np.nanmean(ring0, axis=1)
    d = np.nan_to_num(ring0 - centre[:, None, :])
    _, sv, vt = np.linalg.svd(d, full_matrices=False)  # batched plane fits
    normal = vt[:, 2, :]
    normal = np.where((normal[:, 2] > 0)[:, None], -normal, normal)  # towards the camera
    rms = sv[:, 2] / np.sqrt(np.maximum(on.sum(axis=1), 1))
    score = share * np.exp(-((rms / cfg.max_ring_rms_m) ** 2))
    seg_points = xyz[mask].astype(np.float64)
    centroid = seg_points[np.isfinite(seg_points).all(axis=1)].mean(axis=0)
    centre = np.linalg.norm(P - centroid, axis=1)
    if cfg.centre_scale_m is None:
        rank, order = score, np.argsort(-score)
    else:
        rank = score * np.exp(-((centre / cfg.centre_scale_m) ** 2))
        order = np.argsort(-np.where(score > cfg.min_score, rank, -1.0))  # the seal alone decides what is a site
    sites: list[SuctionSite] = []
    for i in order:  # best first; the clearance test only where it can change the answer
        if score[i] <= cfg.min_score or len(sites) >= cfg.sites_per_segment:
            break
        if any(np.linalg.norm(P[i] - s.point_camera_m) < 2 * cfg.cup_radius_m for s in sites):
            continue
        if not _clear(xyz, uv[i], P[i], normal[i], intr, cfg):
            continue
        sites.append(SuctionSite((float(uv[i, 0]), float(uv[i, 1])), P[i].copy(), normal[i].copy(), float(score[i]),
                                 float(share[i]), float(rms[i]), float(centre[i]), float(rank[i])))
    return sites


def _clear(xyz: np.ndarray, uv: np.ndarray, p: np.ndarray, n: np.ndarray, intr: CameraIntrinsics,
           cfg: SealConfig) -> bool:
    """Whether no point within ``clearance_m`` of the site's axis (pixel ``uv``, point ``p``, normal ``n``)
    rises above its lip plane by more than ``clearance_height_m`` (a taller neighbour would hit the cup)."""
    u, v = int(uv[0]), int(uv[1])
    r = int(math.ceil(cfg.clearance_m * intr.fx / p[2])) + 1
    win = xyz[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].reshape(-1, 3).astype(np.float64)
    win = win[np.isfinite(win).all(axis=1)]
    if not len(win):
        return True
    rel = win - p
    up = rel @ n
    lateral = np.linalg.norm(rel - up[:, None] * n, axis=1)
    return not np.any((lateral < cfg.clearance_m) & (up > cfg.clearance_height_m))
