"""A real depth sensor's failures, put into an ideal depth render: holes, flying pixels, quantisation.

An active stereo or structured-light camera measures depth by triangulation against a projector
(or a second camera) ``b`` metres along its x axis. What it cannot measure, it reports as 0:

* **projector shadow**: a point the projector does not see, because a nearer surface is on the
  projector's ray (the background beside a near edge, on the side away from the projector);
* **steep surfaces**: the angle between the surface normal and the viewing ray beyond
  ``steep_angle_deg`` (a logistic probability), from the depth map's own gradients;
* **depth edges**: a pixel within ``edge_dropout_px`` of one beside a step of more than
  ``edge_step_m`` (the matching window straddles both sides), with probability ``edge_dropout``;
* **dark surfaces**: low grey level of the registered colour image (the projected pattern
  comes back too weak), a dropout probability rising linearly below ``dark_intensity``;
* **speckle**: small random hole blobs.

At depth edges some pixels take a depth between the near and the far side (**flying pixels**,
the matching window straddling both), and the depth comes in steps of the disparity resolution:
``d = f·b / z`` rounded to ``q`` pixels, so ``Δz ≈ z² · q / (f·b)``.

Geometry: the projector is the camera translated by ``(b, 0, 0)`` (camera frame, OpenCV: x right,
y down, z forward), same focal length, parallel axes. A point at pixel ``(u, v)`` and depth ``z``
appears in the projector's image at ``(u − f·b/z, v)``: the same row, so the shadow test is a
per-row z-buffer (:func:`projector_shadow`). Pixels are the depth image's; the pinhole ``fx, fy,
cx, cy`` (pixels) is used, the lens distortion of a registered depth image is ignored (it moves
shadows and normals by a few per cent of their size).

Every function is pure; the random ones take a ``numpy.random.Generator``. Depth arrays are
``(H, W)`` float metres along the optical axis, 0 = missing. numpy + OpenCV only.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from binpick.cell.sim.config import DepthSensorModel
from binpick.cell.sim.lens import add_depth_noise
from binpick.geometry.camera import CameraIntrinsics

__all__ = [
    "dark_dropout_probability",
    "edge_steps",
    "flying_pixels",
    "grey_intensity",
    "incidence_rad",
    "projector_shadow",
    "quantise_disparity",
    "simulate_depth",
    "speckle_holes",
    "steep_dropout_probability",
]


#: Horizontal neighbours whose depths differ by more than this many pixel footprints (z / fx) are
#: not joined into a surface segment in the projector's z-buffer: a slope of 87° or more, i.e. a
#: depth edge (a segment bridging an edge would shade a sliver beside the far side's own edge).
SKIRT_SLOPE = math.tan(math.radians(87.0))


def _check_depth(depth_m: np.ndarray) -> np.ndarray:
    d = np.asarray(depth_m)
    if d.ndim != 2:
        raise ValueError(f"depth_m must be an (H, W) image in metres, got shape {d.shape}")
    return d


def projector_shadow(depth_m: np.ndarray, fx_px: float, baseline_m: float, tol_m: float = 0.003) -> np.ndarray:
    """``(H, W)`` bool: pixels whose point the projector does not see (occluded on its ray).

    Each row is a scanline of the projector's image (parallel axes, x baseline). Every pair of
    horizontally adjacent valid pixels spans a segment of surface; the segments are drawn into
    the projector's row at its integer columns ``u' = u − fx·b/z``, keeping the nearest (inverse
    depth, which is linear along a segment in image space); neighbours across a depth edge
    (:data:`SKIRT_SLOPE`) are not joined. A pixel is shadowed when the nearest surface on its
    projector ray, interpolated at its ``u'``, is more than ``tol_m`` nearer than its own depth.

    Args:
        depth_m: ``(H, W)`` depth, metres, 0 = missing (missing pixels are never shadowed and cast nothing).
        fx_px: focal length of the depth image, pixels (the principal point cancels out: ``u' − u = −fx·b/z``).
        baseline_m: the projector's offset along the camera's x axis, metres (either sign; 0: no shadow).
        tol_m: depth margin, metres.
    """
    d = _check_depth(depth_m).astype(np.float32)
    H, W = d.shape
    valid = np.isfinite(d) & (d > 0)
    if baseline_m == 0 or W < 2 or not valid.any():
        return np.zeros((H, W), bool)
    inv = np.where(valid, 1.0 / np.where(valid, d, 1.0), 0.0).astype(np.float32)  # inverse depth, 1/m
    up = np.arange(W, dtype=np.float32)[None, :] - np.float32(fx_px * baseline_m) * inv  # projector columns
    c_min = int(np.floor(up[valid].min())) - 1
    up -= np.float32(c_min)  # ≥ 1 on valid pixels: buffer columns
    width = int(np.ceil(up[valid].max())) + 2
    # segments between horizontal neighbours (r, u), (r, u + 1) on one surface
    z0, z1 = d[:, :-1], d[:, 1:]
    pair = valid[:, :-1] & valid[:, 1:] & (np.abs(z1 - z0) <= np.float32(SKIRT_SLOPE / fx_px) * np.minimum(z0, z1))
    base = (np.arange(H, dtype=np.int64) * width)[:, None]
    base = np.broadcast_to(base, pair.shape)[pair]
    p0, p1 = up[:, :-1][pair], up[:, 1:][pair]
    w0, w1 = inv[:, :-1][pair], inv[:, 1:][pair]
    c_lo = np.ceil(np.minimum(p0, p1))
    n = np.minimum(np.floor(np.maximum(p0, p1)) - c_lo + 1, 4 * W).astype(np.int64)  # columns crossed
    span = p1 - p0
    span[np.abs(span) < 1e-6] = 1.0
    # most segments cross one column or none; those crossing several (stretched surfaces) are expanded
    many = np.nonzero(n > 1)[0]
    k = n[many]
    seg = np.concatenate([np.nonzero(n >= 1)[0], np.repeat(many, k - 1)])
    step = np.concatenate([np.zeros(int((n >= 1).sum()), np.float32),
                           (np.arange(int((k - 1).sum())) - np.repeat(np.cumsum(k - 1) - (k - 1), k - 1) + 1
                            ).astype(np.float32)])
    col = c_lo[seg] + step
    t = np.clip((col - p0[seg]) / span[seg], 0.0, 1.0)
    buf = np.zeros(H * width, np.float32)  # nearest inverse depth per projector pixel (row-major); 0: nothing
    np.maximum.at(buf, base[seg] + col.astype(np.int64), w0[seg] + t * (w1[seg] - w0[seg]))
    buf = buf.reshape(H, width)
    # the nearest surface on each pixel's projector ray, interpolated between the buffer's columns
    q = np.where(valid, up, np.float32(1.0))
    c0 = q.astype(np.int64)  # q ≥ 0: the floor
    a = q - c0
    b0 = np.take_along_axis(buf, c0, axis=1)
    b1 = np.take_along_axis(buf, c0 + 1, axis=1)
    near = np.where((b0 > 0) & (b1 > 0), (1 - a) * b0 + a * b1, np.maximum(b0, b1))
    # nearer by more than tol_m: 1/near < z − tol  ⇔  near · (z − tol) > 1
    zt = d - np.float32(tol_m)
    return valid & (zt > 0) & (near * zt > 1.0)


def incidence_rad(depth_m: np.ndarray, fx_px: float, fy_px: float, cx_px: float, cy_px: float) -> np.ndarray:
    """``(H, W)`` float32 angle between the surface normal and the viewing ray, radians (0: facing the
    camera, π/2: grazing); NaN where the depth, or both neighbours along a direction, are missing.

    The normal is ``∂P/∂u × ∂P/∂v`` of the back-projected points ``P = z · r``, ``r = ((u−cx)/fx,
    (v−cy)/fy, 1)``: with ``g = (fx·∂z/∂u, fy·∂z/∂v)`` it is ``(−gx, −gy, gx·rx + gy·ry + z)`` and
    its dot product with ``r`` is ``z``. Each depth derivative is taken on the side whose step is
    smaller (an edge pixel keeps its own surface's normal rather than one bridging the edge).
    """
    d = _check_depth(depth_m).astype(np.float32)
    H, W = d.shape
    z = np.where(np.isfinite(d) & (d > 0), d, np.float32(np.nan))

    def derivative(axis: int) -> np.ndarray:
        step = np.diff(z, axis=axis)
        pad = np.full((H, 1) if axis == 1 else (1, W), np.nan, np.float32)
        fwd = np.concatenate([step, pad], axis=axis)
        bwd = np.concatenate([pad, step], axis=axis)
        return np.where(np.isnan(bwd) | (np.abs(fwd) < np.abs(bwd)), fwd, bwd)

    gx = derivative(1) * np.float32(fx_px)
    gy = derivative(0) * np.float32(fy_px)
    rx = ((np.arange(W, dtype=np.float32) - np.float32(cx_px)) / np.float32(fx_px))[None, :]
    ry = ((np.arange(H, dtype=np.float32) - np.float32(cy_px)) / np.float32(fy_px))[:, None]
    nz = gx * rx + gy * ry + z
    cos = z / np.sqrt((gx * gx + gy * gy + nz * nz) * (rx * rx + ry * ry + 1))
    with np.errstate(invalid="ignore"):
        return np.arccos(np.clip(cos, 0.0, 1.0))


def steep_dropout_probability(incidence: np.ndarray, angle_deg: float, softness_deg: float) -> np.ndarray:
    """Logistic dropout probability of an incidence angle (radians): ½ at ``angle_deg``, rising over
    ``softness_deg``; 0 where the angle is NaN (unknown)."""
    x = (np.degrees(np.asarray(incidence, np.float64)) - angle_deg) / softness_deg
    with np.errstate(over="ignore"):
        p = 1.0 / (1.0 + np.exp(-x))
    return np.where(np.isnan(p), 0.0, p)


def grey_intensity(rgb_u8: np.ndarray) -> np.ndarray:
    """``(H, W)`` grey level 0..1 (ITU-R BT.601 weights) of an ``(H, W, 3)`` uint8 RGB image."""
    rgb = np.asarray(rgb_u8)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb_u8 must be an (H, W, 3) uint8 image, got {rgb.dtype} {rgb.shape}")
    return (rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])) / 255.0


def dark_dropout_probability(intensity: np.ndarray, dark_intensity: float, dark_dropout: float) -> np.ndarray:
    """Dropout probability of a grey level 0..1: ``dark_dropout`` at black, falling linearly to 0 at
    ``dark_intensity`` (and 0 above it)."""
    if dark_intensity <= 0:
        return np.zeros(np.shape(intensity))
    return dark_dropout * np.clip(1.0 - np.asarray(intensity, np.float64) / dark_intensity, 0.0, 1.0)


def speckle_holes(shape: tuple[int, int], fraction: float, radius_px: int, rng: np.random.Generator) -> np.ndarray:
    """``shape`` bool: random disc blobs of ``radius_px`` covering about ``fraction`` of the pixels
    (blob centres a Bernoulli field whose rate gives that coverage: 1 − exp(−rate · disc area))."""
    if fraction <= 0:
        return np.zeros(shape, bool)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))
    rate = -math.log(1.0 - fraction) / int(k.sum())
    seeds = (rng.random(shape) < rate).astype(np.uint8)
    return cv2.dilate(seeds, k).astype(bool)


def edge_steps(depth_m: np.ndarray, step_m: float) -> np.ndarray:
    """``(H, W)`` float32 signed depth step (metres) from each pixel to its farthest-off valid
    4-neighbour where that step exceeds ``step_m`` (a depth edge), else 0."""
    d = _check_depth(depth_m).astype(np.float32)
    z = np.where(np.isfinite(d) & (d > 0), d, np.float32(np.nan))
    best = np.zeros(d.shape, np.float32)
    for axis in (0, 1):
        step = np.nan_to_num(np.diff(z, axis=axis), nan=0.0)  # z[i + 1] − z[i]; 0 beside a hole
        pad = np.zeros((1, d.shape[1]) if axis == 0 else (d.shape[0], 1), np.float32)
        for nb in (np.concatenate([step, pad], axis=axis), -np.concatenate([pad, step], axis=axis)):
            best = np.where(np.abs(nb) > np.abs(best), nb, best)
    return np.where(np.abs(best) > step_m, best, 0.0).astype(np.float32)


def flying_pixels(depth_m: np.ndarray, step_m: float, fraction: float, rng: np.random.Generator,
                  steps: np.ndarray | None = None) -> np.ndarray:
    """A copy of ``depth_m`` in which ``fraction`` of the edge pixels (:func:`edge_steps`: a valid
    4-neighbour more than ``step_m`` away) take a depth between their own and that neighbour's:
    ``z + t · (z_nb − z)``, ``t`` uniform in 0.15..0.85. ``steps``: :func:`edge_steps` of ``depth_m``
    and ``step_m`` if already computed."""
    d = _check_depth(depth_m).astype(np.float32)
    best = edge_steps(d, step_m) if steps is None else steps
    pick = (best != 0) & (rng.random(d.shape) < fraction)
    t = rng.uniform(0.15, 0.85, size=d.shape).astype(np.float32)
    return np.where(pick, d + t * best, d).astype(np.float32)


def quantise_disparity(depth_m: np.ndarray, fx_px: float, baseline_m: float, step_px: float) -> np.ndarray:
    """Depth whose disparity ``fx·|b| / z`` is rounded to multiples of ``step_px`` (0 stays 0; a depth
    whose disparity rounds to 0 becomes 0, out of range). Steps ``Δz ≈ z² · step_px / (fx·|b|)``."""
    d = _check_depth(depth_m).astype(np.float64)
    fb = fx_px * abs(baseline_m)
    if step_px <= 0 or fb <= 0:
        return d.astype(np.float32)
    valid = np.isfinite(d) & (d > 0)
    disp = np.round(fb / np.where(valid, d, 1.0) / step_px) * step_px
    ok = valid & (disp > 0)
    return np.where(ok, fb / np.where(ok, disp, 1.0), 0.0).astype(np.float32)


def simulate_depth(depth_m: np.ndarray, intrinsics: CameraIntrinsics, model: DepthSensorModel,
                   noise_sigma_at_1m: float, rng: np.random.Generator, rgb_u8: np.ndarray | None = None) -> np.ndarray:
    """What the sensor reports for an ideal ``(H, W)`` depth render (metres, 0 = none).

    In order: flying pixels at the render's edges; holes (projector shadow, steep, depth edge,
    dark where ``rgb_u8`` is the registered ``(H, W, 3)`` colour image, speckle) set to 0; the Gaussian noise
    of :func:`binpick.cell.sim.lens.add_depth_noise` (σ = ``noise_sigma_at_1m`` · z²); the
    disparity quantisation. ``model.enabled`` false: only the noise, drawing exactly what
    :func:`add_depth_noise` draws (frames as before the model existed).

    Args:
        depth_m: ``(H, W)`` float32 planar depth, metres.
        intrinsics: the depth image's camera (``(W, H)`` its size; pinhole part used).
        model: the sensor's failures.
        noise_sigma_at_1m: Gaussian depth noise σ at 1 m, metres (0: none).
        rng: the only source of randomness.
        rgb_u8: registered colour image for the dark dropout; None (e.g. a separate depth sensor
            whose pixels are not the colour image's) leaves it out.

    Returns:
        ``(H, W)`` float32 depth, metres, 0 = missing.
    """
    d = _check_depth(depth_m).astype(np.float32)
    if (intrinsics.height, intrinsics.width) != d.shape:
        raise ValueError(f"depth_m has shape {d.shape}, its intrinsics are {intrinsics.width}x{intrinsics.height}")
    if not model.enabled:
        return add_depth_noise(d, noise_sigma_at_1m, rng) if noise_sigma_at_1m > 0 else d
    K = intrinsics
    holes = projector_shadow(d, K.fx, model.baseline_m, model.shadow_tol_m)
    p = steep_dropout_probability(incidence_rad(d, K.fx, K.fy, K.cx, K.cy), model.steep_angle_deg,
                                  model.steep_softness_deg)
    if rgb_u8 is not None:
        if np.shape(rgb_u8)[:2] != d.shape:
            raise ValueError(f"rgb_u8 {np.shape(rgb_u8)} is not registered to the depth image {d.shape}")
        dark = dark_dropout_probability(grey_intensity(rgb_u8), model.dark_intensity, model.dark_dropout)
        p = 1.0 - (1.0 - p) * (1.0 - dark)
    steps = edge_steps(d, model.edge_step_m)
    if model.edge_dropout > 0:
        edge = (steps != 0).astype(np.uint8)
        r = model.edge_dropout_px
        edge = cv2.dilate(edge, np.ones((2 * r + 1, 2 * r + 1), np.uint8)).astype(bool) if r else edge.astype(bool)
        p = np.where(edge, 1.0 - (1.0 - p) * (1.0 - model.edge_dropout), p)
    holes |= rng.random(d.shape) < p
    holes |= speckle_holes(d.shape, model.speckle_fraction, model.speckle_radius_px, rng)
    out = flying_pixels(d, model.edge_step_m, model.flying_fraction, rng, steps) if model.flying_fraction > 0 else d
    out = np.where(holes, 0.0, out).astype(np.float32)
    if noise_sigma_at_1m > 0:
        out = add_depth_noise(out, noise_sigma_at_1m, rng)
    return quantise_disparity(out, K.fx, model.baseline_m, model.disparity_step_px)
