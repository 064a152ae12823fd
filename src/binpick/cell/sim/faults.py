"""Fault injection helpers: corrupted frames and bumps of the bin contents."""

from __future__ import annotations

import numpy as np


def corrupt_frame(image: np.ndarray, other: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Replace a random band of ``image`` by the same band of another shot.

    Seed 001 §6.1 saw this on 2 % of its frames: part of the image belonged to
    an earlier capture. ``other`` has the image's shape.
    """
    h, w = image.shape[:2]
    out = image.copy()
    band_h = int(rng.integers(max(1, h // 5), max(2, h // 2)))
    top = int(rng.integers(0, h - band_h + 1))
    out[top : top + band_h] = other[top : top + band_h]
    if np.array_equal(out, image):  # the other shot is identical: shift it so the fault shows
        out[top : top + band_h] = np.roll(image[top : top + band_h], w // 7, axis=1)
    return out


def bump_velocities(n_parts: int, rng: np.random.Generator, speed_m_s: float = 0.5) -> np.ndarray:
    """(n,6) free-joint velocities that shove the parts sideways and a little up."""
    v = np.zeros((n_parts, 6))
    ang = rng.uniform(0.0, 2 * np.pi, n_parts)
    v[:, 0] = speed_m_s * np.cos(ang)
    v[:, 1] = speed_m_s * np.sin(ang)
    v[:, 2] = rng.uniform(0.2, 0.5, n_parts)
    v[:, 3:] = rng.normal(0.0, 3.0, (n_parts, 3))
    return v
