"""Resize coefficient η of a pasted cut-out, paper eq (1)–(9).

Symbols (paper §3.1): the cut-out covers ``w_obj × h_obj`` metres and has
``m_obj × n_obj`` pixels (width × height); the background view covers
``w_back × h_back`` metres of the working plane in ``m_back × n_back`` pixels.

Eq (1) as printed::

    η_x = (w_obj / w_back) · (h_back / h_obj) · μ_x                      (1)

Eq (2)::

    η_y = (h_obj / h_back) · (n_back / n_obj) · μ_y                      (2)

Eq (2) is "fraction of the view the object covers × pixels of the view per
pixel of the cut-out", i.e. the pixel scale factor. Eq (1) as printed has
``h_back / h_obj`` where the symmetric form has ``m_back / m_obj``; the printed
form does not depend on any resolution (a 0.1 × 0.05 m part on a 1 × 0.5 m view
gives η_x = 1 whatever the pixel counts), so it cannot be a pixel scale. We
implement the symmetric form by default (``eta_x_form="pixel"``) and the printed
one on request (``"printed"``); eq (8) carries the same factor and is treated
the same way.

Eq (3)–(4), radial distortion of undistorted normalized coordinates (x, y)::

    x̃ = x + x [k1 (x² + y²) + k2 (x² + y²)²]                             (3)
    ỹ = y + y [k1 (x² + y²) + k2 (x² + y²)²]                             (4)

Eq (5), least squares ``k = (DᵀD)⁻¹ Dᵀ d`` for ``k = [k1, k2]ᵀ``.
Eq (6)–(9): η ≈ Δx̃/Δx, so μ is the diagonal of the Jacobian of (3)–(4)::

    μ_x = 1 + 2 k1 x² + 4 k2 x² r² + k1 r² + k2 r⁴                       (8)
    μ_y = 1 + 2 k1 y² + 4 k2 y² r² + k1 r² + k2 r⁴                       (9)

with ``r = sqrt(x² + y²)``, evaluated at the paste point.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics

__all__ = [
    "base_ratio", "radial_mu", "resize_coefficient", "fit_k1_k2", "normalized_coords",
    "intrinsics_for_size",
]


def base_ratio(
    w_obj: float, h_obj: float, w_back: float, h_back: float,
    m_obj: int, n_obj: int, m_back: int, n_back: int, eta_x_form: str = "pixel",
) -> tuple[float, float]:
    """The μ-free part of eq (1)–(2): background pixels per cut-out pixel.

    Args:
        w_obj, h_obj: physical width/height of the cut-out image extent, metres.
        w_back, h_back: physical width/height of the background view, metres.
        m_obj, n_obj: cut-out width/height in pixels.
        m_back, n_back: background width/height in pixels.
        eta_x_form: ``"pixel"`` → ``(w_obj/w_back)·(m_back/m_obj)``;
            ``"printed"`` → ``(w_obj/w_back)·(h_back/h_obj)`` exactly as printed.

    Returns:
        ``(η_x, η_y)`` for μ = 1, dimensionless.
    """
    if eta_x_form == "printed":
        bx = (w_obj / w_back) * (h_back / h_obj)
    else:
        bx = (w_obj / w_back) * (m_back / m_obj)
    by = (h_obj / h_back) * (n_back / n_obj)
    return float(bx), float(by)


def radial_mu(x: np.ndarray | float, y: np.ndarray | float, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """Distortion factors μ_x, μ_y of eq (8)–(9) at undistorted normalized ``(x, y)``.

    Args:
        x, y: undistorted normalized image coordinates (dimensionless), any equal shapes.
        k1, k2: radial distortion coefficients.

    Returns:
        ``(μ_x, μ_y)`` arrays of the broadcast shape.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    r2 = x * x + y * y
    mu_x = 1.0 + 2.0 * k1 * x * x + 4.0 * k2 * x * x * r2 + k1 * r2 + k2 * r2 * r2
    mu_y = 1.0 + 2.0 * k1 * y * y + 4.0 * k2 * y * y * r2 + k1 * r2 + k2 * r2 * r2
    return mu_x, mu_y


def resize_coefficient(base: tuple[float, float], mu: tuple[float, float]) -> tuple[float, float]:
    """η = base · μ, eq (1)–(2) (equivalently (8)–(9) with μ from :func:`radial_mu`)."""
    return float(base[0] * mu[0]), float(base[1] * mu[1])


def normalized_coords(uv: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """``(N, 2)`` normalized coordinates ``((u - cx)/fx, (v - cy)/fy)`` of ``(N, 2)`` pixels.

    The paste grid is an ideal (undistorted) pixel layout, so these are the
    undistorted ``(x, y)`` of eq (3)–(4) at which eq (8)–(9) are evaluated.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([(uv[:, 0] - intr.cx) / intr.fx, (uv[:, 1] - intr.cy) / intr.fy])


def fit_k1_k2(xy: np.ndarray, xy_d: np.ndarray) -> tuple[float, float]:
    """Eq (5): least-squares ``[k1, k2]`` from undistorted ``(N, 2)`` and distorted ``(N, 2)`` points.

    Rows of D are ``[x r², x r⁴]`` and ``[y r², y r⁴]``; ``d = [x̃ - x, ỹ - y]``.
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    xy_d = np.asarray(xy_d, dtype=np.float64).reshape(-1, 2)
    r2 = (xy * xy).sum(axis=1)
    D = np.concatenate([np.column_stack([xy[:, 0] * r2, xy[:, 0] * r2 * r2]),
                        np.column_stack([xy[:, 1] * r2, xy[:, 1] * r2 * r2])])
    d = np.concatenate([xy_d[:, 0] - xy[:, 0], xy_d[:, 1] - xy[:, 1]])
    k = np.linalg.solve(D.T @ D, D.T @ d)
    return float(k[0]), float(k[1])


def intrinsics_for_size(intr: CameraIntrinsics, width: int, height: int, name: str = "background") -> CameraIntrinsics:
    """The calibration rescaled to a background of ``width × height`` pixels.

    Raises:
        CalibrationError: when the aspect ratio differs by more than 1 % (another camera).
    """
    if (intr.width, intr.height) == (width, height):
        return intr
    sx, sy = width / intr.width, height / intr.height
    if abs(sx / sy - 1.0) > 0.01:
        raise CalibrationError(
            f"{name} is {width}x{height} px but the calibration is for {intr.width}x{intr.height} px "
            "(different aspect ratio): calibrate the camera that took the backgrounds, or synthesise without "
            "distortion (no_distortion=true)", setting=("no_distortion", "true"), scope="synthesis"
        )
    return dataclasses.replace(intr, width=width, height=height, fx=intr.fx * sx, fy=intr.fy * sy,
                               cx=(intr.cx + 0.5) * sx - 0.5, cy=(intr.cy + 0.5) * sy - 0.5)
