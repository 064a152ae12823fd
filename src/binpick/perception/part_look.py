"""What the part looks like, from its photos: silhouette size, colour and shape, and the check.

Both levels of the two-level recipe see objects that are not the part (interferents,
stains, parts of other sizes); a silhouette counts as the part only when its metric
area and its chromaticity match what the part photos show, and (seen from straight
above, where the outline is the part's) its shape. Chromaticity ``(r, g) / (r + g + b)``
drops brightness, so the check holds in weak and strong light; shapes are compared
after centring, scaling and turning, so position, distance and heading drop out.
Where a silhouette fails, :func:`part_silhouette` tries what it may hide: holes the
network left inside the part, and stains of other colours it merged with the part.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from binpick.perception.blobs import fill_holes, largest_component

__all__ = ["PartLook", "LookConfig", "chromaticity", "area_bounds_m2", "looks_like_part", "canonical_shape",
           "shape_references", "shape_similarity", "part_coloured", "part_silhouette"]

SHAPE_GRID_PX = 64  # side of the canonical shape image
SHAPE_AREA_PX = 700.0  # a canonical silhouette's area on it
SHAPE_TURNS = 24  # reference rotations, 15° apart


@dataclass(frozen=True)
class PartLook:
    """Silhouette areas (m², one per photographed pose of every part) and each part's mean chromaticity
    ``(r, g) / (r + g + b)`` (one per part type: a mixture of differently coloured parts has several)."""

    areas_m2: tuple[float, ...]
    chromas: tuple[tuple[float, float], ...]
    # canonical photo silhouettes, turned and mirrored (shape_references)
    shapes: tuple[np.ndarray, ...] = field(default=(), repr=False)


@dataclass(frozen=True)
class LookConfig:
    """Tolerances of :func:`looks_like_part`.

    Attributes:
        area_ratio: ``(low, high)``: the silhouette's area must lie within these factors of the smallest
            and the largest area the part photos show.
        max_chroma_dist: the silhouette's mean chromaticity must lie this close to the photos'.
    """

    # below 0.5: a part mostly covered; above 1.3: two touching parts seen as one (a cuboid standing on its
    # 40 × 35 mm end shows 0.6 of the flat photo's area)
    area_ratio: tuple[float, float] = (0.5, 1.3)
    max_chroma_dist: float = 0.08
    # Below this aligned IoU with every photo silhouette the blob is another shape (a round stain of the part's
    # colour and size, in the cell). Used where a mask is given (the overhead first level).
    min_shape_iou: float = 0.86
    # A pixel is of the part's colour this close to its chromaticity (looser than the mean's tolerance:
    # one pixel is noisier than a silhouette's mean, most of all in weak light).
    max_pixel_chroma_dist: float = 0.10


def chromaticity(rgb_pixels: np.ndarray) -> tuple[float, float]:
    """Mean ``(r, g) / (r + g + b)`` of ``(N, 3)`` pixels: colour without brightness (black pixels skipped)."""
    p = np.asarray(rgb_pixels, np.float64).reshape(-1, 3)
    p = p[p.sum(axis=1) > 3.0]
    if not len(p):
        return (1 / 3, 1 / 3)
    c = p[:, :2] / p.sum(axis=1, keepdims=True)
    return float(c[:, 0].mean()), float(c[:, 1].mean())


def area_bounds_m2(look: PartLook, cfg: LookConfig = LookConfig()) -> tuple[float, float]:
    """The smallest and largest silhouette area (m²) :func:`looks_like_part` accepts."""
    return cfg.area_ratio[0] * min(look.areas_m2), cfg.area_ratio[1] * max(look.areas_m2)


def looks_like_part(rgb_pixels: np.ndarray, area_m2: float, look: PartLook, cfg: LookConfig = LookConfig(),
                    mask: np.ndarray | None = None) -> bool:
    """Whether a silhouette of ``area_m2`` whose pixels are ``rgb_pixels`` (``(N, 3)``) is the part; with its
    ``mask`` (``(H, W)`` bool, seen from straight above) and reference shapes, its shape is compared too."""
    lo, hi = area_bounds_m2(look, cfg)
    if not lo <= area_m2 <= hi:
        return False
    r, g = chromaticity(rgb_pixels)
    if min(float(np.hypot(r - c[0], g - c[1])) for c in look.chromas) > cfg.max_chroma_dist:
        return False
    return mask is None or not look.shapes or shape_similarity(mask, look.shapes) >= cfg.min_shape_iou


def canonical_shape(mask: np.ndarray) -> np.ndarray:
    """``(H, W)`` bool silhouette → ``(SHAPE_GRID_PX,)*2`` bool: centred on its centroid, scaled to
    ``SHAPE_AREA_PX`` pixels (position and size drop out; rotation stays)."""
    m = np.ascontiguousarray(mask, np.uint8)
    mom = cv2.moments(m, binaryImage=True)
    if mom["m00"] <= 0:
        return np.zeros((SHAPE_GRID_PX, SHAPE_GRID_PX), bool)
    cx, cy = mom["m10"] / mom["m00"], mom["m01"] / mom["m00"]
    A = cv2.getRotationMatrix2D((cx, cy), 0.0, float(np.sqrt(SHAPE_AREA_PX / mom["m00"])))
    A[:, 2] += (SHAPE_GRID_PX / 2 - cx, SHAPE_GRID_PX / 2 - cy)
    return cv2.warpAffine(m, A, (SHAPE_GRID_PX, SHAPE_GRID_PX), flags=cv2.INTER_LINEAR) > 0


def shape_references(masks: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Every photo silhouette canonical, turned in :data:`SHAPE_TURNS` steps and mirrored."""
    c = SHAPE_GRID_PX / 2
    out = []
    for mask in masks:
        base = canonical_shape(mask).astype(np.uint8)
        for flipped in (base, base[:, ::-1].copy()):
            for k in range(SHAPE_TURNS):
                R = cv2.getRotationMatrix2D((c, c), 360.0 * k / SHAPE_TURNS, 1.0)
                out.append(cv2.warpAffine(flipped, R, (SHAPE_GRID_PX, SHAPE_GRID_PX), flags=cv2.INTER_NEAREST) > 0)
    return tuple(out)


def shape_similarity(mask: np.ndarray, references: tuple[np.ndarray, ...]) -> float:
    """The best IoU of ``mask``'s canonical shape with any reference (1: the same shape)."""
    a = canonical_shape(mask)
    return max(float((a & r).sum()) / max(float((a | r).sum()), 1.0) for r in references)


def part_coloured(rgb: np.ndarray, look: PartLook, max_dist: float) -> np.ndarray:
    """``(H, W)`` bool: pixels of ``rgb`` (``(H, W, 3)``) whose chromaticity lies within ``max_dist`` of a
    part's (black pixels are not)."""
    p = np.asarray(rgb, np.float64)
    total = p.sum(axis=2)
    lit = total > 3.0
    total = np.maximum(total, 1.0)
    r, g = p[..., 0] / total, p[..., 1] / total
    dist = np.min([np.hypot(r - c[0], g - c[1]) for c in look.chromas], axis=0)
    return lit & (dist <= max_dist)


def part_silhouette(rgb: np.ndarray, mask: np.ndarray, m2_per_px2: float, look: PartLook,
                    cfg: LookConfig = LookConfig()) -> np.ndarray | None:
    """The part's silhouette within a segmented blob seen from straight above, or None.

    Tried in turn, the first that :func:`looks_like_part` accepts: the blob as it is; its outline filled
    (the network left a hole inside the part); its pixels of the part's colour, opened, the largest piece
    and filled (the part lies on a stain of another colour that the network merged with it). A stain of
    the part's own colour keeps its shape through all three, so the shape check still passes over it.

    Args:
        rgb: ``(H, W, 3)`` uint8 image the blob was segmented from.
        mask: ``(H, W)`` bool blob.
        m2_per_px2: square metres one pixel covers on the working plane.
        look: the part's areas, colour and shapes from its photos.
        cfg: tolerances.
    """
    if rgb.shape[:2] != mask.shape:
        raise ValueError(f"rgb {rgb.shape} and mask {mask.shape} must have the same height and width")
    tries = [mask, fill_holes(mask)]
    if look.shapes:
        coloured = (mask & part_coloured(rgb, look, cfg.max_pixel_chroma_dist)).astype(np.uint8)
        coloured = cv2.morphologyEx(coloured, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        tries.append(fill_holes(largest_component(coloured)))
    for k, m in enumerate(tries):
        if k and np.array_equal(m, tries[k - 1]):
            continue
        if m.any() and looks_like_part(rgb[m], float(m.sum()) * m2_per_px2, look, cfg, m):
            return m
    return None
