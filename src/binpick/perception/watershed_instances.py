"""Instances from a surface / border class map (paper 5.1): distance transform, normalised to [0, 1]
and thresholded to cores; the cores are the watershed markers that grow back over the part's
pixels; one instance per grown region, with its most interior point as the suction point.

Two modes (:class:`WatershedConfig` ``mode``):

* ``"agnostic"`` (default): the classes only say *object* (any surface or border class) and
  *border*. The markers come from the distance transform of the border-free foreground (every
  surface class together); the regions grow over the whole foreground, first over their own
  surface, then over the border band, so two parts touching along their bands meet in its
  middle; each instance's class is the vote of its pixels. The scale comes from the image: the
  typical part radius is the area-weighted median of the surface components' peak distances,
  and a core must reach ``marker_ratio`` of it to be a marker, a region ``min_area_ratio`` of
  the median region to be kept, so the same scene at 3× the pixels gives the same instances.
  A part whose surface the network paints in two classes stays one part.
* ``"per_class"``: each surface class on its own with absolute pixel limits (the first
  implementation, tuned on the cell's fixed scale).

Pixels: ``(u, v) = (column, row)``, pixel centres at integers (OpenCV).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from binpick.errors import ConfigError, UnknownNameError

__all__ = ["Instance", "WatershedConfig", "interior_point", "split_instances", "typical_radius_px"]

_NORMALISE = ("image", "component")
_MODES = ("agnostic", "per_class")


@dataclass(frozen=True)
class Instance:
    """One part instance of :func:`split_instances`.

    Attributes:
        label: its value in the returned label map (1..N).
        class_id: its surface class: the one it was grown from (``"per_class"``), or the object class
            most of its pixels (surface or border) vote for (``"agnostic"``).
        centre_px: ``(u, v)`` pixel of maximum distance to the region's outline (the
            most interior point, best for a suction cup); the mean of a tied plateau.
        area_px: region size in pixels (surface + border).
        bbox_xywh: ``(u0, v0, width, height)`` pixels.
        centroid_px: ``(u, v)`` mean of the region's pixels (may lie outside a concave region).
        class_share: share of the region's pixels that vote for ``class_id``, in (0, 1].
    """

    label: int
    class_id: int
    centre_px: tuple[float, float]
    area_px: int
    bbox_xywh: tuple[int, int, int, int]
    centroid_px: tuple[float, float]
    class_share: float = 1.0


@dataclass(frozen=True)
class WatershedConfig:
    """Post-processing parameters.

    Attributes:
        mode: ``"agnostic"`` (instances from the foreground and the border class, class by vote,
            limits relative to the image's typical part) or ``"per_class"`` (each surface class on
            its own, limits in pixels), see the module docstring.
        threshold: cores are pixels with normalised distance >= threshold, in (0, 1]
            (the paper keeps 0.4–1.0).
        normalise: ``"image"`` divides each class's distance map by its global maximum
            (the paper; small noise blobs fall below the threshold); ``"component"``
            (default) divides each connected component by its own maximum: partly
            occluded parts keep a core, and noise blobs are dropped by ``min_area_px``.
            On 20 held-out cell bins it found 281 of 293 parts against the paper's
            rule's 269 (instance F1 0.962 against 0.951).
        min_core_px: cores smaller than this (pixels) are not markers (both modes).
        min_area_px: grown regions smaller than this (pixels) are dropped (both modes).
        marker_ratio: ``"agnostic"``: a core is a marker only where its peak distance reaches this
            share of the image's typical part radius (smaller surface pieces, slivers and noise, are
            taken in by the part they touch, or dropped).
        min_area_ratio: ``"agnostic"``: regions smaller than this share of the image's median region
            are dropped.
    """

    mode: str = "agnostic"
    threshold: float = 0.4
    normalise: str = "component"
    min_core_px: int = 4
    min_area_px: int = 30
    marker_ratio: float = 0.3
    min_area_ratio: float = 0.1

    def __post_init__(self) -> None:
        if self.mode not in _MODES:
            raise UnknownNameError("watershed mode", self.mode, _MODES)
        if not 0.0 < float(self.threshold) <= 1.0:
            raise ConfigError(f"threshold must be in (0, 1] (normalised distance), got {self.threshold}")
        if self.normalise not in _NORMALISE:
            raise UnknownNameError("normalise mode", self.normalise, _NORMALISE)
        if int(self.min_core_px) < 1 or int(self.min_area_px) < 0:
            raise ConfigError(f"min_core_px must be >= 1 and min_area_px >= 0 pixels, "
                              f"got {self.min_core_px} and {self.min_area_px}")
        if not 0.0 <= float(self.marker_ratio) <= 1.0 or not 0.0 <= float(self.min_area_ratio) <= 1.0:
            raise ConfigError(f"marker_ratio and min_area_ratio must be shares in [0, 1], "
                              f"got {self.marker_ratio} and {self.min_area_ratio}")


def _distance(mask: np.ndarray) -> np.ndarray:
    """``(H, W)`` float32 Euclidean distance (pixels) of each mask pixel to the nearest non-mask pixel; the
    image edge is no outline (a part cut by it goes on), a mask without outline gets the image's size."""
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.minimum(dist, np.float32(max(mask.shape)))


def _normalised_distance(mask: np.ndarray, mode: str) -> np.ndarray:
    """``(H, W)`` float32 :func:`_distance` scaled to [0, 1]: by its maximum, or each component's own."""
    return _normalise(_distance(mask), mask, mode)


def _normalise(dist: np.ndarray, mask: np.ndarray, mode: str) -> np.ndarray:
    if mode == "image":
        return dist / max(float(dist.max()), 1e-9)
    n, cc = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    peak = np.asarray(ndimage.maximum(dist, cc, index=np.arange(n)), np.float32)
    peak[0] = 1.0
    return dist / np.maximum(peak, 1e-9)[cc]


def typical_radius_px(dist: np.ndarray, mask: np.ndarray) -> float:
    """The image's typical part radius (pixels): the median, weighted by area, of the peak distances of the
    8-connected components of ``mask`` (``dist`` its distance transform); 0 for an empty mask.

    Weighting by area lets the parts decide, not the many small pieces noise and slivers leave."""
    n, cc = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return 0.0
    peak = np.asarray(ndimage.maximum(dist, cc, index=np.arange(1, n)), np.float64)
    area = np.bincount(cc.ravel(), minlength=n)[1:].astype(np.float64)
    order = np.argsort(peak)
    cum = np.cumsum(area[order])
    return float(peak[order][np.searchsorted(cum, 0.5 * cum[-1])])


def _markers(core: np.ndarray, min_core_px: int, dist: np.ndarray | None = None, min_peak_px: float = 0.0
             ) -> np.ndarray:
    """``(H, W)`` int32: 0 none, 1.. one id per 8-connected core of at least ``min_core_px`` pixels (and,
    with ``dist``, whose largest distance reaches ``min_peak_px``), in raster order."""
    n, cc, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, np.int32)
    ok = stats[:, cv2.CC_STAT_AREA] >= min_core_px
    if dist is not None and n > 1:
        ok &= np.asarray(ndimage.maximum(dist, cc, index=np.arange(n)), np.float64) >= min_peak_px
    big = np.flatnonzero(ok)
    big = big[big > 0]
    keep[big] = np.arange(1, len(big) + 1)
    return keep[cc]


def _grow(markers: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Watershed from ``markers`` (1..K) over ``allowed``; ``(H, W)`` int32 0 none, 1..K.

    The image is the flat ``allowed`` mask, so the regions grow at the same speed
    (a geodesic split between the cores). The watershed lines OpenCV leaves between
    regions and along the outline (where a region meets the background marker) go
    to the nearest region; allowed pixels not connected to any core stay 0.
    """
    m = np.pad(np.where(allowed, markers + 1, 1).astype(np.int32), 1, constant_values=1)  # 1 = background
    m[np.pad(allowed & (markers == 0), 1)] = 0  # to be flooded
    img = np.pad(np.where(allowed, 255, 0).astype(np.uint8), 1)
    cv2.watershed(cv2.merge([img, img, img]), m)
    grown = np.maximum(m[1:-1, 1:-1] - 1, 0)  # watershed lines (-1) and background -> 0
    n, cc = cv2.connectedComponents(allowed.astype(np.uint8), connectivity=8)
    seeded = np.zeros(n, bool)
    seeded[np.unique(cc[markers > 0])] = True
    gap = allowed & (grown == 0) & seeded[cc]
    if gap.any():
        _, (iv, iu) = ndimage.distance_transform_edt(grown == 0, return_indices=True)
        grown[gap] = grown[iv[gap], iu[gap]]
    return grown.astype(np.int32)


def interior_point(region: np.ndarray) -> tuple[float, float]:
    """The most interior pixel ``(u, v)`` of a non-empty bool ``(H, W)`` region: the maximum of its distance
    transform (the image edge counts as outline); a plateau (a rectangle's mid-line) gives its middle."""
    v, u = np.nonzero(region)
    u0, v0, u1, v1 = u.min(), v.min(), u.max() + 1, v.max() + 1
    crop = np.pad(region[v0:v1, u0:u1].astype(np.uint8), 1)
    dist = cv2.distanceTransform(crop, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    pv, pu = np.nonzero(dist >= dist.max() - 1e-4)
    cu, cv_ = pu.mean(), pv.mean()
    ru, rv = round(float(cu)), round(float(cv_))
    if dist[rv, ru] < dist.max() - 1.0:  # a split plateau: take its pixel nearest to the mean
        j = int(np.argmin((pu - cu) ** 2 + (pv - cv_) ** 2))
        cu, cv_ = float(pu[j]), float(pv[j])
    return float(cu + u0 - 1), float(cv_ + v0 - 1)


def _instance(region: np.ndarray, label: int, class_id: int, class_share: float = 1.0) -> Instance:
    """Instance values of the bool ``(H, W)`` ``region``."""
    v, u = np.nonzero(region)
    u0, v0, u1, v1 = u.min(), v.min(), u.max() + 1, v.max() + 1
    return Instance(label, class_id, interior_point(region), len(u),
                    (int(u0), int(v0), int(u1 - u0), int(v1 - v0)), (float(u.mean()), float(v.mean())), class_share)


def split_instances(
    class_map: np.ndarray,
    surface_classes: Sequence[int],
    border_classes: Sequence[int] | None,
    cfg: WatershedConfig,
) -> tuple[np.ndarray, list[Instance]]:
    """Split a class map into part instances (``cfg.mode``, see the module docstring).

    ``"agnostic"``: the distance transform (Euclidean) of the surface pixels (any surface class),
    normalised (``cfg.normalise``), cores where it is ``>= cfg.threshold``; a core is a marker when
    it has ``cfg.min_core_px`` pixels and its peak distance reaches ``cfg.marker_ratio`` × the
    image's :func:`typical_radius_px`. The markers grow (geodesic watershed) over their surface,
    then over the whole foreground (surface and border pixels of every class). Regions below
    ``cfg.min_area_ratio`` × the median region or ``cfg.min_area_px`` are dropped; each region's
    class is the object class of most of its pixels (surface ``c`` and its border count for ``c``).

    ``"per_class"``: per surface class ``c`` the same cores of ``class_map == c`` (at least
    ``cfg.min_core_px`` pixels), grown over the pixels of class ``c`` and of its border class
    ``border_classes[i]``; regions below ``cfg.min_area_px`` are dropped.

    Args:
        class_map: ``(H, W)`` integer class per pixel (e.g. the argmax of the network).
        surface_classes: the surface class ids, e.g. ``[1, 2]``.
        border_classes: the border class of each surface class (same length), or None.
        cfg: mode and thresholds.

    Returns:
        ``(H, W)`` int32 label map (0 = none, 1..N unique over all classes; ``"per_class"``: in
        class then raster order of the cores, ``"agnostic"``: raster order of the cores) and the N
        instances, ``instances[i].label == i + 1``.
    """
    class_map = np.asarray(class_map)
    if class_map.ndim != 2 or not np.issubdtype(class_map.dtype, np.integer):
        raise ConfigError(f"class_map must be an (H, W) integer class map, got {class_map.dtype} {class_map.shape}")
    surf = [int(c) for c in surface_classes]
    border = [None] * len(surf) if border_classes is None else [int(c) for c in border_classes]
    if not surf or len(border) != len(surf):
        raise ConfigError(f"need >= 1 surface class and one border class per surface class (or None), "
                          f"got {surf} and {border_classes}")
    used = surf + [b for b in border if b is not None]
    if len(set(used)) != len(used):
        raise ConfigError(f"surface and border classes must all differ, got {surf} and {border}")
    if cfg.mode == "per_class":
        return _split_per_class(class_map, surf, border, cfg)
    return _split_agnostic(class_map, surf, border, cfg)


def _split_per_class(class_map: np.ndarray, surf: list[int], border: list[int | None], cfg: WatershedConfig
                     ) -> tuple[np.ndarray, list[Instance]]:
    labels = np.zeros(class_map.shape, np.int32)
    instances: list[Instance] = []
    for c, b in zip(surf, border, strict=True):
        mask = class_map == c
        if not mask.any():
            continue
        markers = _markers(_normalised_distance(mask, cfg.normalise) >= cfg.threshold, int(cfg.min_core_px))
        if not markers.any():
            continue
        grown = _grow(markers, mask | (class_map == b) if b is not None else mask)
        area = np.bincount(grown.ravel())
        for k in np.flatnonzero(area >= max(int(cfg.min_area_px), 1)):
            if k == 0:
                continue
            region = grown == k
            labels[region] = len(instances) + 1
            instances.append(_instance(region, len(instances) + 1, c))
    return labels, instances


def _object_index(class_map: np.ndarray, surf: list[int], border: list[int | None]) -> np.ndarray:
    """``(H, W)`` int32: 0 background, ``i + 1`` where the pixel is surface ``surf[i]`` or its border."""
    lut_size = int(max([*surf, *(b for b in border if b is not None), int(class_map.max(initial=0))])) + 1
    lut = np.zeros(lut_size, np.int32)
    for i, (c, b) in enumerate(zip(surf, border, strict=True)):
        lut[c] = i + 1
        if b is not None:
            lut[b] = i + 1
    return lut[np.clip(class_map, 0, lut_size - 1)] * (class_map >= 0)


def _split_agnostic(class_map: np.ndarray, surf: list[int], border: list[int | None], cfg: WatershedConfig
                    ) -> tuple[np.ndarray, list[Instance]]:
    labels = np.zeros(class_map.shape, np.int32)
    obj = _object_index(class_map, surf, border)
    surface = np.isin(class_map, surf)
    if not surface.any():
        return labels, []
    dist = _distance(surface)
    core = _normalise(dist, surface, cfg.normalise) >= cfg.threshold
    radius = typical_radius_px(dist, surface)
    markers = _markers(core & surface, int(cfg.min_core_px), dist, float(cfg.marker_ratio) * radius)
    if not markers.any():
        return labels, []
    grown = _grow(_grow(markers, surface), obj > 0)
    area = np.bincount(grown.ravel())
    kept = np.flatnonzero(area)
    kept = kept[kept > 0]
    floor = max(float(cfg.min_area_ratio) * float(np.median(area[kept])), float(cfg.min_area_px), 1.0)
    kept = kept[area[kept] >= floor]
    n_obj = len(surf) + 1
    votes = np.bincount(grown.ravel() * n_obj + obj.ravel(), minlength=len(area) * n_obj).reshape(-1, n_obj)
    instances: list[Instance] = []
    for k in kept:
        region = grown == k
        winner = int(np.argmax(votes[k, 1:]))
        share = float(votes[k, 1 + winner]) / float(area[k])
        labels[region] = len(instances) + 1
        instances.append(_instance(region, len(instances) + 1, surf[winner], share))
    return labels, instances
