"""Paste grid and rotations, paper eq (10)–(12), and the random keep fraction p.

Eq (10)–(11), paste points on the working plane (metres)::

    x_i = i / n_x · w_back,   i = 1, 2, …, n_x                            (10)
    y_j = j / n_y · h_back,   j = 1, 2, …, n_y                            (11)

Eq (12), rotations of the cut-out::

    θ_k = k / n_θ · 360°,     k = 1, 2, …, n_θ                            (12)

Then a random fraction p of the ``n_x · n_y · n_θ`` combinations is kept.

Pixel convention (OpenCV): pixel centres at integers, so the image spans
``[-0.5, W - 0.5]``. Metres ``x ∈ [0, w_back]`` map linearly onto that span:
``u = x / w_back · W - 0.5``; the series-1 label is ``m = x / w_back = (u + 0.5) / W``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "grid_points_m", "rotations_deg", "metres_to_pixels", "pixels_to_mn", "keep_indices",
    "candidate_shape", "unravel_candidate",
]

_KEEP_STREAM = 0x6B656570  # "keep": the keep-fraction draw has its own RNG stream


def grid_points_m(n_x: int, n_y: int, w_back: float, h_back: float, mode: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    """Paste coordinates of eq (10)–(11).

    Args:
        n_x, n_y: number of points across / down.
        w_back, h_back: background view size, metres.
        mode: ``"paper"`` → ``i = 1..n_x`` exactly as printed; ``"centered"`` → ``i - 1/2``
            (every point inside the view).

    Returns:
        ``xs`` of shape ``(n_x,)`` and ``ys`` of shape ``(n_y,)`` in metres.
    """
    off = 0.5 if mode == "centered" else 0.0
    i = np.arange(1, n_x + 1, dtype=np.float64) - off
    j = np.arange(1, n_y + 1, dtype=np.float64) - off
    return i / n_x * w_back, j / n_y * h_back


def rotations_deg(n_theta: int) -> np.ndarray:
    """``(n_θ,)`` rotations θ_k = k / n_θ · 360° for k = 1..n_θ, eq (12), degrees."""
    return np.arange(1, n_theta + 1, dtype=np.float64) / n_theta * 360.0


def metres_to_pixels(x_m: float, y_m: float, w_back: float, h_back: float, width: int, height: int) -> tuple[float, float]:
    """Plane point (metres from the view's top-left) → pixel ``(u, v)`` of a ``width × height`` image."""
    return x_m / w_back * width - 0.5, y_m / h_back * height - 0.5


def pixels_to_mn(u: float, v: float, width: int, height: int) -> tuple[float, float]:
    """Pixel ``(u, v)`` → series-1 label ``(m, n) = ((u + 0.5) / W, (v + 0.5) / H)`` ∈ [0, 1]²."""
    return (u + 0.5) / width, (v + 0.5) / height


def keep_indices(n_total: int, p: float, seed: int) -> np.ndarray:
    """The kept combinations: ``round(p · n_total)`` (at least 1) distinct indices, sorted.

    The draw depends only on ``(seed, n_total, p)``.
    """
    n_keep = max(1, int(round(p * n_total)))
    if n_keep >= n_total:
        return np.arange(n_total, dtype=np.int64)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), _KEEP_STREAM]))
    return np.sort(rng.choice(n_total, size=n_keep, replace=False)).astype(np.int64)


def candidate_shape(n_backgrounds: int, n_parts: int, n_theta: int, n_y: int, n_x: int) -> tuple[int, ...]:
    """Shape of the combination space: (background, part, k, j, i), row-major."""
    return (n_backgrounds, n_parts, n_theta, n_y, n_x)


def unravel_candidate(c: int, shape: tuple[int, ...]) -> tuple[int, int, int, int, int]:
    """Combination number → 0-based (background, part, k-1, j-1, i-1)."""
    b, p, k, j, i = (int(v) for v in np.unravel_index(int(c), shape))
    return b, p, k, j, i
