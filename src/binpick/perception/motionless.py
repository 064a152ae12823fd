"""Seed 000 §3: a part is motionless once it has moved less than 12 mm over 1 s."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["is_motionless"]


def is_motionless(track: Sequence[tuple[float, np.ndarray]], window_s: float = 1.0, tol_m: float = 0.012) -> bool:
    """Whether the located positions stayed within ``tol_m`` of each other over the last ``window_s``.

    Args:
        track: ``(time_s, position_m)`` observations, oldest first; positions ``(2,)`` or ``(3,)``.
        window_s: how long the part must have been observed still, seconds.
        tol_m: the largest displacement still counted as motionless, metres.

    Returns:
        False until the track spans at least ``window_s``; then whether every
        observation in the window lies within ``tol_m`` of every other one.
    """
    if not track:
        return False
    t_end = track[-1][0]
    if t_end - track[0][0] < window_s - 1e-9:
        return False
    window = np.array([np.asarray(p, float) for t, p in track if t >= t_end - window_s - 1e-9])
    spread = np.linalg.norm(window[:, None, :] - window[None, :, :], axis=-1).max()
    return bool(spread < tol_m)
