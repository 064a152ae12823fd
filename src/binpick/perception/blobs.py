"""Part silhouettes in a segmentation: connected components, centroids and in-plane orientation."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Blob", "find_blobs", "nearest_blob", "largest_component", "fill_holes"]


@dataclass(frozen=True)
class Blob:
    """One connected silhouette.

    Attributes:
        centroid_px: ``(2,)`` ``(u, v)`` centre of the silhouette's area, pixels.
        area_px: pixel count.
        angle_rad: direction of the major axis in the image, from +u towards +v, in (−π/2, π/2].
        elongation: major/minor axis ratio (≥ 1); near 1 the in-plane angle is undefined.
        bbox_px: ``(u0, v0, width, height)``.
        mask: ``(H, W)`` bool, this blob only.
    """

    centroid_px: np.ndarray
    area_px: int
    angle_rad: float
    elongation: float
    bbox_px: tuple[int, int, int, int]
    mask: np.ndarray

    @property
    def has_orientation(self) -> bool:
        """Whether the silhouette is elongated enough for its angle to mean something."""
        return self.elongation >= 1.15


def find_blobs(prob: np.ndarray, threshold: float = 0.5, min_area_px: int = 80, open_px: int = 3) -> list[Blob]:
    """Connected components of ``prob > threshold`` after a small opening, largest first.

    Args:
        prob: ``(H, W)`` foreground probability (or a 0/1 mask).
        threshold: foreground cut.
        min_area_px: smaller components are noise and are dropped.
        open_px: side of the square opening kernel (0 = none).
    """
    if prob.ndim != 2:
        raise ValueError(f"prob must be (H, W), got {prob.shape}")
    binary = (prob > threshold).astype(np.uint8)
    if open_px > 1:
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((open_px, open_px), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    blobs = [_blob(labels == i, stats[i]) for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_area_px]
    return sorted(blobs, key=lambda b: -b.area_px)


def _blob(mask: np.ndarray, stat: np.ndarray) -> Blob:
    v, u = np.nonzero(mask)
    c = np.array([u.mean(), v.mean()])
    cov = np.cov(np.vstack([u - c[0], v - c[1]])) if len(u) > 2 else np.eye(2)
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    angle = float(np.arctan2(major[1], major[0]))
    angle = angle - np.pi if angle > np.pi / 2 else angle + np.pi if angle <= -np.pi / 2 else angle
    elong = float(np.sqrt(max(evals[1], 1e-9) / max(evals[0], 1e-9)))
    bbox = tuple(int(x) for x in stat[:4])
    return Blob(c, int(stat[cv2.CC_STAT_AREA]), angle, elong, bbox, mask)


def nearest_blob(blobs: list[Blob], uv_px: np.ndarray) -> Blob | None:
    """The blob whose centroid is nearest to ``uv_px`` (``(2,)`` pixels), or None."""
    if not blobs:
        return None
    return min(blobs, key=lambda b: float(np.linalg.norm(b.centroid_px - np.asarray(uv_px, float))))


def largest_component(mask: np.ndarray) -> np.ndarray:
    """``(H, W)`` bool: the largest 8-connected component of ``mask`` (all False when it is empty)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, dtype=bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``(H, W)`` bool: ``mask`` with every region it encloses filled (what its outline holds)."""
    padded = np.pad(mask.astype(np.uint8), 1)
    cv2.floodFill(padded, np.zeros((padded.shape[0] + 2, padded.shape[1] + 2), np.uint8), (0, 0), 2)
    return (padded != 2)[1:-1, 1:-1]
