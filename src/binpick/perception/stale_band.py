"""A stale band in a camera frame: rows that are bit-identical to the previous frame's.

A camera's sensor noise makes two captures differ in almost every pixel, even of a still scene. A band of
rows that matches the previous capture exactly is a stale buffer: part of the frame belongs to an earlier
shot (seed 001 §6.1 saw this on 2 % of its frames). Without sensor noise (a noiseless render) still
regions repeat exactly, so nothing can be told apart, and nothing is flagged.
"""

from __future__ import annotations

import numpy as np

__all__ = ["stale_band_rows"]


def stale_band_rows(rgb: np.ndarray, previous_rgb: np.ndarray | None, min_rows_frac: float = 0.05,
                    equal_frac: float = 0.995, noisy_frac: float = 0.5) -> tuple[int, int] | None:
    """The longest band of rows of ``rgb`` equal to ``previous_rgb``, as ``(top, bottom)`` rows (bottom
    exclusive), or None when there is none, or when the frames do not differ elsewhere (no sensor noise).

    Args:
        rgb: ``(H, W, 3)`` uint8 frame.
        previous_rgb: the same camera's previous ``(H, W, 3)`` frame (None, or another size: nothing to compare).
        min_rows_frac: the shortest band that counts, as a fraction of ``H`` (at least 4 rows).
        equal_frac: a row is stale when at least this fraction of its pixels is identical.
        noisy_frac: the frame has sensor noise when the median row outside the band has fewer identical
            pixels than this.
    """
    if previous_rgb is None or previous_rgb.shape != rgb.shape or rgb.ndim != 3:
        return None
    same = np.all(rgb == previous_rgb, axis=2).mean(axis=1)  # (H,) identical fraction per row
    stale = same >= equal_frac
    if not stale.any() or stale.all():
        return None
    # the longest run of stale rows
    edges = np.flatnonzero(np.diff(np.r_[0, stale.astype(np.int8), 0]))
    starts, ends = edges[::2], edges[1::2]
    k = int(np.argmax(ends - starts))
    top, bottom = int(starts[k]), int(ends[k])
    if bottom - top < max(4, int(np.ceil(min_rows_frac * rgb.shape[0]))):
        return None
    rest = np.r_[same[:top], same[bottom:]]
    if rest.size == 0 or float(np.median(rest)) >= noisy_frac:
        return None
    return top, bottom
