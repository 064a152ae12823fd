"""Colour-to-depth pixel mapping of a Kinect-like RGB-D sensor, seed 003 eq (1) (§III-C).

The Kinect's depth image (512 x 424) has a lower resolution than its colour
image (1920 x 1080), and the grasp position is found in the colour image. Eq (1)
maps a colour pixel to the depth pixel that sees the same point with a
per-axis scale and offset::

    u_d = l_x · u_c + b_x
    v_d = l_y · v_c + b_y

(the paper's ``x, y`` are the pixel coordinates ``u, v`` here). The depth read
there is ``z_1`` of eq (2), which back-projects the *colour* pixel with the colour
camera's intrinsics ``M_in`` (eq 3): that is :func:`binpick.geometry.camera.backproject`
(``backproject(uv_color, depth_at_color_pixels(...), intr_color)``) and is not
repeated here.

Pixels follow :mod:`binpick.geometry.camera`: ``(u, v) = (column, row)``,
centres at integers, in both images.

What eq (1) assumes. For two ideal pinhole cameras that share their centre and
orientation, eq (1) is exact with ``l_x = fx_d / fx_c`` and
``b_x = cx_d − l_x · cx_c`` (likewise in ``y``): :func:`color_depth_map_from_intrinsics`.
A real Kinect's two cameras are a few centimetres apart, so the true offset
depends on depth (parallax ``fx_d · t / Z`` depth pixels for a baseline ``t``);
a fitted ``b`` is right at the distance of the calibration target, and lens
distortion is ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError, ImageError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["ColorDepthMap", "color_depth_map_from_intrinsics", "depth_at_color_pixels", "fit_color_depth_map"]


def _uv(x: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2 or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be a finite (N, 2) array of (u, v) pixels, got shape {a.shape}")
    return a


@dataclass(frozen=True)
class ColorDepthMap:
    """Eq (1): ``u_d = l_x · u_c + b_x``, ``v_d = l_y · v_c + b_y`` (colour pixel → depth pixel).

    Attributes:
        l_x, l_y: scale, depth pixels per colour pixel (about 0.34 for a Kinect v2).
        b_x, b_y: offset, depth pixels.
    """

    l_x: float
    l_y: float
    b_x: float
    b_y: float

    def __post_init__(self) -> None:
        for name in ("l_x", "l_y", "b_x", "b_y"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ConfigError(f"{name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)
        if self.l_x == 0.0 or self.l_y == 0.0:
            raise ConfigError(f"l_x and l_y must be non-zero (depth px per colour px), got {self.l_x}, {self.l_y}")

    def apply(self, uv_color_px: ArrayLike) -> np.ndarray:
        """``(N, 2)`` depth-image pixels ``(u_d, v_d)`` of ``(N, 2)`` colour-image pixels ``(u_c, v_c)``."""
        uv = _uv(uv_color_px, "uv_color_px")
        return uv * np.array([self.l_x, self.l_y]) + np.array([self.b_x, self.b_y])

    def inverse(self) -> ColorDepthMap:
        """The depth → colour map (``u_c = u_d / l_x − b_x / l_x``, likewise in ``v``)."""
        return ColorDepthMap(1.0 / self.l_x, 1.0 / self.l_y, -self.b_x / self.l_x, -self.b_y / self.l_y)


def _paper_axis(c: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """Scale as the ratio of mean pair lengths in both images, offset as the mean residual."""
    order = np.argsort(c, kind="stable")
    c, d = c[order], d[order]
    s = (len(c) + 1) // 2  # pair the i-th smallest with the (i + ⌈N/2⌉)-th: long, disjoint baselines
    scale = float(np.sum(d[s:] - d[:len(c) - s]) / np.sum(c[s:] - c[:len(c) - s]))
    return scale, float(np.mean(d - scale * c))


def _lstsq_axis(c: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    cm, dm = c.mean(), d.mean()
    scale = float(np.sum((c - cm) * (d - dm)) / np.sum((c - cm) ** 2))
    return scale, float(dm - scale * cm)


def fit_color_depth_map(
    uv_color_px: ArrayLike, uv_depth_px: ArrayLike, method: Literal["paper", "lstsq"] = "paper"
) -> ColorDepthMap:
    """Eq (1) from corresponding pixels of the colour and the depth image (§III-C).

    ``"paper"`` follows §III-C: the scale ``l`` of each axis is the ratio of a
    length measured in both images, averaged over several measurements (the
    paper measures a rectangle's side in both frames ten times), then the offset
    ``b`` is the average of ``u_d − l · u_c`` over all correspondences (ten in the
    paper). With point correspondences the "lengths" are those of pairs formed
    per axis by sorting on the colour coordinate and pairing the ``i``-th
    smallest with the ``(i + ⌈N/2⌉)``-th, so each spans about half the spread,
    like a side of the calibration rectangle; ``l = mean(Δu_d) / mean(Δu_c)``
    (the ratio of the mean lengths, which a short, noisy pair cannot upset as
    it would a mean of ratios). This is Wald's grouping estimator of a slope.

    ``"lstsq"`` is the ordinary least-squares line per axis. Both are exact on
    noise-free correspondences. With independent noise in the measured depth
    pixels least squares has the smallest variance of all linear unbiased fits;
    its slope is the mean of all pairwise ratios weighted by ``Δu_c²``. For
    points spread over the image the two differ little (10 board corners with
    ±0.5 px noise: a median error over the board of about 0.21 px for
    ``"paper"`` and 0.20 px for ``"lstsq"``); the paper's needs only sums, which
    suits a calibration done by hand.

    Args:
        uv_color_px: ``(N, 2)`` pixels in the colour image.
        uv_depth_px: ``(N, 2)`` the same points' pixels in the depth image.
        method: ``"paper"`` or ``"lstsq"``.

    Returns:
        The fitted :class:`ColorDepthMap`.
    """
    c = _uv(uv_color_px, "uv_color_px")
    d = _uv(uv_depth_px, "uv_depth_px")
    if c.shape != d.shape:
        raise ConfigError(f"uv_color_px and uv_depth_px must list the same correspondences, got {c.shape} "
                          f"and {d.shape}")
    if len(c) < 2 or np.ptp(c[:, 0]) == 0 or np.ptp(c[:, 1]) == 0:
        raise ConfigError(f"fitting eq (1) needs >= 2 correspondences whose colour pixels differ in both u "
                          f"and v (got {len(c)}): spread the calibration points over the image")
    if method == "paper":
        fit = _paper_axis
    elif method == "lstsq":
        fit = _lstsq_axis
    else:
        raise UnknownNameError("fit method", str(method), ("paper", "lstsq"))
    l_x, b_x = fit(c[:, 0], d[:, 0])
    l_y, b_y = fit(c[:, 1], d[:, 1])
    if l_x == 0.0 or l_y == 0.0:
        raise ConfigError("the depth pixels do not change with the colour pixels (scale 0): check the "
                          "correspondences are of the same points in both images")
    return ColorDepthMap(l_x, l_y, b_x, b_y)


def _pinhole(K: CameraIntrinsics | ArrayLike, name: str) -> tuple[float, float, float, float]:
    if isinstance(K, CameraIntrinsics):
        if K.has_distortion:
            raise ConfigError(f"{name} has lens distortion, which eq (1) cannot represent: pass "
                              f"{name}.without_distortion() and use undistorted pixels (undistort_pixels)")
        return K.fx, K.fy, K.cx, K.cy
    M = np.asarray(K, dtype=np.float64)
    if (M.shape != (3, 3) or not np.all(np.isfinite(M)) or M[0, 1] != 0.0 or M[1, 0] != 0.0
            or not np.array_equal(M[2], [0.0, 0.0, 1.0]) or M[0, 0] <= 0 or M[1, 1] <= 0):
        raise ConfigError(f"{name} must be a CameraIntrinsics or a (3, 3) [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] "
                          f"with fx, fy > 0, got {M.tolist()}")
    return float(M[0, 0]), float(M[1, 1]), float(M[0, 2]), float(M[1, 2])


def color_depth_map_from_intrinsics(
    K_color: CameraIntrinsics | ArrayLike, K_depth: CameraIntrinsics | ArrayLike
) -> ColorDepthMap:
    """The exact eq (1) of two distortion-free pinhole cameras with a common centre and orientation.

    A point at normalised coordinates ``x = X/Z`` is at ``u_c = fx_c x + cx_c`` and
    ``u_d = fx_d x + cx_d``, hence ``l_x = fx_d / fx_c`` and ``b_x = cx_d − l_x cx_c``
    (likewise in ``y``). This is the ground truth of a simulated sensor, to test
    :func:`fit_color_depth_map` against.

    Args:
        K_color, K_depth: the colour and the depth camera, as
            :class:`~binpick.geometry.camera.CameraIntrinsics` (without distortion)
            or ``(3, 3)`` camera matrices (pixels).
    """
    fxc, fyc, cxc, cyc = _pinhole(K_color, "K_color")
    fxd, fyd, cxd, cyd = _pinhole(K_depth, "K_depth")
    l_x, l_y = fxd / fxc, fyd / fyc
    return ColorDepthMap(l_x, l_y, cxd - l_x * cxc, cyd - l_y * cyc)


def depth_at_color_pixels(depth_m: np.ndarray, uv_color_px: ArrayLike, cmap: ColorDepthMap) -> np.ndarray:
    """Depth ``z_1`` of eq (2) for colour pixels: the depth image at their eq (1) depth pixel.

    The depth pixel is rounded to the nearest one (``floor(x + 0.5)``). Feed the
    result with the colour pixels and the colour intrinsics to
    :func:`binpick.geometry.camera.backproject` for eq (2); use
    :func:`binpick.geometry.depth.point_at` instead for a robust window median.

    Args:
        depth_m: ``(H, W)`` planar depth image in metres; 0, negative or
            non-finite = no measurement.
        uv_color_px: ``(N, 2)`` colour-image pixels.
        cmap: the colour → depth map.

    Returns:
        ``(N,)`` float64 depth in metres; NaN where the depth pixel is outside the
        depth image or has no measurement.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2 or depth.size == 0:
        raise ImageError(f"depth_m must be an (H, W) depth image in metres, got shape {depth.shape}")
    uv = np.floor(cmap.apply(uv_color_px) + 0.5).astype(np.int64)
    h, w = depth.shape
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    z = np.full(len(uv), np.nan)
    z[inside] = depth[uv[inside, 1], uv[inside, 0]]
    z[~(np.isfinite(z) & (z > 0))] = np.nan
    return z
