"""Simulated lens: turn an ideal pinhole render into what a distorted camera sees.

The renderer (OpenGL/MuJoCo) can only make a square-pixel pinhole image whose
principal point is the canvas centre. :func:`plan_lens` picks such a *render*
canvas, with the camera's focal length, large enough to contain every ray the
real (distorted, possibly off-centre) *camera* sees, and precomputes the
``cv2.remap`` maps; :func:`apply_lens` resamples each rendered image (RGB,
depth, segmentation) into the camera image. numpy + OpenCV only.

Pixels follow the OpenCV convention (centres at integers, ``(u, v) = (col, row)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.geometry.camera import CameraIntrinsics, distort_normalized, undistort_pixels

__all__ = ["LensModel", "plan_lens", "apply_lens", "add_sensor_noise", "add_depth_noise"]

#: Margin (pixels) kept between every remap sample and the render canvas edge.
MARGIN_PX = 2.0


@dataclass(frozen=True, eq=False)
class LensModel:
    """Render canvas and resampling maps of one camera.

    Attributes:
        camera: intrinsics the user/calibration sees (with distortion).
        render: ideal pinhole canvas to render: no distortion, the same fx, fy,
            principal point exactly at ``((W_r - 1) / 2, (H_r - 1) / 2)``.
        map_x, map_y: ``(camera.height, camera.width)`` float32 maps for
            ``cv2.remap``: for every output (distorted) pixel, the render pixel
            ``(u, v)`` to sample. Read-only.
    """

    camera: CameraIntrinsics
    render: CameraIntrinsics
    map_x: np.ndarray
    map_y: np.ndarray

    def __post_init__(self) -> None:
        shape = (self.camera.height, self.camera.width)
        for name in ("map_x", "map_y"):
            m = getattr(self, name)
            if m.shape != shape or m.dtype != np.float32:
                raise ValueError(
                    f"{name} must be float32 of shape {shape} (camera H, W), got {m.dtype} {m.shape}"
                )
            m.setflags(write=False)
        if self.render.has_distortion:
            raise ValueError("render intrinsics must have no distortion")

    @property
    def render_fovy_rad(self) -> float:
        """Full vertical field of view (radians) to give the renderer for the render canvas."""
        return 2.0 * math.atan((self.render.height / 2.0) / self.render.fy)

    @property
    def is_identity(self) -> bool:
        """True when the render canvas is the camera image itself (no resampling needed)."""
        return self.render == self.camera


def _canvas_size(offsets: np.ndarray, margin: float) -> int:
    """Smallest canvas size whose centre ``(n - 1) / 2`` keeps ``offsets`` ``margin`` px inside."""
    half = max(-float(offsets.min()), float(offsets.max())) + margin
    return max(1, math.ceil(2.0 * half + 1.0 - 1e-6))


def plan_lens(camera: CameraIntrinsics, max_render_px: int = 2048) -> LensModel:
    """Plan the ideal render canvas and remap tables for a (distorted) camera.

    Every output pixel is undistorted (:func:`undistort_pixels`); the canvas is
    centred on the render principal point and sized so that every sample lies at
    least 2 px inside it. With no distortion the samples are the camera pixel grid
    itself, so no margin is added: a centred camera then gets ``render ==
    camera`` and identity maps.

    Args:
        camera: intrinsics of the real camera; needs square pixels (``fx == fy``
            to 1e-9 relative), since a render canvas has square pixels.
        max_render_px: largest allowed canvas width and height.

    Returns:
        The :class:`LensModel`.

    Raises:
        ValueError: non-square pixels; a distortion that is not invertible over
            the image; or a canvas that would exceed ``max_render_px``.
    """
    if not math.isclose(camera.fx, camera.fy, rel_tol=1e-9):
        raise ValueError(
            "the render canvas has square pixels, so the camera needs fx == fy; "
            f"got fx={camera.fx}, fy={camera.fy}"
        )
    W, H = camera.width, camera.height
    uu, vv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    uv = np.column_stack([uu.ravel(), vv.ravel()])
    ideal = undistort_pixels(uv, camera)
    if camera.has_distortion:
        xy = (ideal - (camera.cx, camera.cy)) / (camera.fx, camera.fy)
        back = distort_normalized(xy, camera.dist) * (camera.fx, camera.fy) + (camera.cx, camera.cy)
        err = np.abs(back - uv).max(axis=1)
        if not np.all(np.isfinite(err)) or err.max() > 1e-3:
            raise ValueError(
                f"distortion {camera.dist} (k1, k2, p1, p2, k3) cannot be inverted over the "
                f"{W}x{H} image (the lens model folds back; max error {np.nanmax(err):.3g} px)"
            )
    off = ideal - (camera.cx, camera.cy)  # offsets from the principal point, pixels
    margin = MARGIN_PX if camera.has_distortion else 0.0
    W_r, H_r = _canvas_size(off[:, 0], margin), _canvas_size(off[:, 1], margin)
    if W_r > max_render_px or H_r > max_render_px:
        raise ValueError(
            f"distortion {camera.dist} (k1, k2, p1, p2, k3) with principal point ({camera.cx}, {camera.cy}) "
            f"needs a {W_r}x{H_r} render canvas, more than max_render_px={max_render_px}"
        )
    cx_r, cy_r = (W_r - 1) / 2.0, (H_r - 1) / 2.0
    render = CameraIntrinsics(W_r, H_r, camera.fx, camera.fy, cx_r, cy_r)
    if render == camera:
        return LensModel(camera, camera, uu.astype(np.float32), vv.astype(np.float32))
    map_x = (off[:, 0] + cx_r).reshape(H, W).astype(np.float32)
    map_y = (off[:, 1] + cy_r).reshape(H, W).astype(np.float32)
    return LensModel(camera, render, map_x, map_y)


_CV_LINEAR_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)


def apply_lens(lens: LensModel, image: np.ndarray, nearest: bool = False) -> np.ndarray:
    """Resample a render-canvas image into the camera image.

    Args:
        lens: from :func:`plan_lens`.
        image: ``(H_r, W_r)`` or ``(H_r, W_r, C)`` image on the render canvas.
        nearest: nearest-neighbour sampling, for depth and segmentation ids so
            values are never blended (exact for any dtype). Otherwise bilinear,
            for RGB (integer dtypes are rounded back).

    Returns:
        ``(H, W)`` or ``(H, W, C)`` camera image with the input's dtype.
    """
    image = np.asarray(image)
    want = (lens.render.height, lens.render.width)
    if image.ndim not in (2, 3) or image.shape[:2] != want:
        raise ValueError(
            f"image must have shape ({want[0]}, {want[1]}) or ({want[0]}, {want[1]}, C) "
            f"(the render canvas H_r, W_r), got {image.shape}"
        )
    if lens.is_identity:
        return image.copy()
    if nearest:
        iu = np.clip(np.floor(lens.map_x + 0.5).astype(np.intp), 0, want[1] - 1)
        iv = np.clip(np.floor(lens.map_y + 0.5).astype(np.intp), 0, want[0] - 1)
        return image[iv, iu]
    src = image if image.dtype in _CV_LINEAR_DTYPES else image.astype(np.float64)
    chans = [src] if src.ndim == 2 else [src[..., i : i + 4] for i in range(0, src.shape[2], 4)]
    mx, my = lens.map_x, lens.map_y
    outs = [
        cv2.remap(np.ascontiguousarray(c), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        for c in chans
    ]
    if image.ndim == 3:
        outs = [o.reshape(o.shape[0], o.shape[1], -1) for o in outs]
    out = outs[0] if len(outs) == 1 else np.concatenate(outs, axis=2)
    if out.dtype != image.dtype:
        if np.issubdtype(image.dtype, np.integer):
            info = np.iinfo(image.dtype)
            out = np.clip(np.rint(out), info.min, info.max)
        out = out.astype(image.dtype)
    return out


def add_sensor_noise(rgb_u8: np.ndarray, sigma_dn: float, rng: np.random.Generator) -> np.ndarray:
    """Add zero-mean gaussian sensor noise.

    Args:
        rgb_u8: uint8 image of any shape, e.g. ``(H, W, 3)``.
        sigma_dn: standard deviation in digital numbers (0–255 scale), ``>= 0``.
        rng: random generator (the only source of randomness).

    Returns:
        uint8 image of the same shape, rounded and clipped to ``[0, 255]``.
    """
    rgb = np.asarray(rgb_u8)
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb_u8 must be a uint8 image, got {rgb.dtype}")
    if not (math.isfinite(sigma_dn) and sigma_dn >= 0):
        raise ValueError(f"sigma_dn must be a finite value >= 0 (digital numbers), got {sigma_dn}")
    if sigma_dn == 0:
        return rgb.copy()
    noisy = rgb.astype(np.float64) + rng.normal(0.0, sigma_dn, size=rgb.shape)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def add_depth_noise(depth_m: np.ndarray, sigma_at_1m: float, rng: np.random.Generator) -> np.ndarray:
    """``depth_m`` plus gaussian noise of σ = ``sigma_at_1m`` · z² (z in metres); unknown (0) stays 0."""
    noisy = depth_m + rng.standard_normal(depth_m.shape).astype(np.float32) * np.float32(sigma_at_1m) * depth_m**2
    return np.where(depth_m > 0, noisy, 0.0).astype(np.float32)
