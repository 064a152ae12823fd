"""What the part looks like, from its photos: silhouette size and colour, and the check against both.

Both levels of the two-level recipe see objects that are not the part (interferents,
stains, parts of other sizes); a silhouette counts as the part only when its metric
area and its chromaticity match what the part photos show. Chromaticity
``(r, g) / (r + g + b)`` drops brightness, so the check holds in weak and strong light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PartLook", "LookConfig", "chromaticity", "area_bounds_m2", "looks_like_part"]


@dataclass(frozen=True)
class PartLook:
    """Silhouette areas (m², one per photographed pose) and mean chromaticity ``(r, g) / (r + g + b)``."""

    areas_m2: tuple[float, ...]
    chroma: tuple[float, float]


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


def looks_like_part(rgb_pixels: np.ndarray, area_m2: float, look: PartLook, cfg: LookConfig = LookConfig()) -> bool:
    """Whether a silhouette of ``area_m2`` whose pixels are ``rgb_pixels`` (``(N, 3)``) is the part."""
    lo, hi = area_bounds_m2(look, cfg)
    if not lo <= area_m2 <= hi:
        return False
    r, g = chromaticity(rgb_pixels)
    return float(np.hypot(r - look.chroma[0], g - look.chroma[1])) <= cfg.max_chroma_dist
