"""Grasp-patch sampling of seed 003 (§III-B, §IV-B, Fig. 7) and patch cropping.

The pose-estimation network scores image patches centred on randomly sampled
grasp positions (§III-B: "the grasping position is the center of the sampled
patch"). §IV-B compares three sampling regions for a fixed number of patches:

1. ``"image"``: anywhere in the image (the baseline of [26]);
2. ``"box"``: inside the detection's bounding box;
3. ``"contour"``: inside the instance's mask (contour), the method the paper
   keeps: it wins most for thin, long objects lying at a slant, whose box is
   mostly background (Table 3).

Pixel conventions (as :mod:`binpick.geometry.camera`)
-----------------------------------------------------
* Points are ``(u, v) = (column, row)`` pixels, centres at integers. Samples are
  pixel centres, drawn uniformly and independently (with replacement) from the
  allowed pixels, so the patch cropped around a sample is centred exactly on it.
* Boxes are ``(x, y, w, h)`` in pixels with the meaning of OpenCV's ``cv2.Rect``
  (as :mod:`binpick.perception.pose_labels`): edges at ``u = x − 0.5``,
  ``u = x + w − 0.5`` (and likewise in ``v``); a pixel is inside when its centre
  is in ``[x − 0.5, x + w − 0.5) × [y − 0.5, y + h − 0.5)``. Floats are allowed.
* Masks are ``(H, W)`` images of the instance, non-zero (or True) = inside.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import cv2
import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError, ImageError, UnknownNameError

__all__ = [
    "MAX_SAMPLES", "SAMPLING_METHODS", "SamplingMethod", "allowed_pixels", "crop_patches", "sample_grasp_points",
]

SamplingMethod = Literal["image", "box", "contour"]
SAMPLING_METHODS: tuple[str, ...] = ("image", "box", "contour")
MAX_SAMPLES = 10_000


def _image_hw(image_shape: Sequence[int]) -> tuple[int, int]:
    shape = tuple(image_shape)
    if len(shape) not in (2, 3) or any(isinstance(s, bool) or int(s) != s or s <= 0 for s in shape):
        raise ImageError(f"image_shape must be (H, W) or (H, W, C) positive integers, got {shape}")
    return int(shape[0]), int(shape[1])


def _box_ranges(box: ArrayLike, h: int, w: int) -> tuple[range, range]:
    b = np.asarray(box, dtype=np.float64)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or b[2] <= 0 or b[3] <= 0:
        raise ConfigError(f"box must be finite (x, y, w, h) pixels with w, h > 0, got {np.asarray(box).tolist()}")
    x, y, bw, bh = b
    # pixel centres c with x - 0.5 <= c < x + w - 0.5, clipped to the image
    cols = range(max(int(np.ceil(x - 0.5)), 0), min(int(np.ceil(x + bw - 0.5)), w))
    rows = range(max(int(np.ceil(y - 0.5)), 0), min(int(np.ceil(y + bh - 0.5)), h))
    if len(cols) == 0 or len(rows) == 0:
        raise ImageError(f"box {b.tolist()} contains no pixel centre of the {w} x {h} (W x H) image: "
                         "pass the box of a detection in this image")
    return rows, cols


def _mask_pixels(mask: ArrayLike, h: int, w: int, margin_px: int) -> np.ndarray:
    m = np.asarray(mask)
    if m.shape != (h, w):
        raise ImageError(f"mask is {m.shape}, but the image is {(h, w)} (H, W): pass the instance mask "
                         "at the image's resolution")
    if isinstance(margin_px, bool) or int(margin_px) != margin_px or margin_px < 0:
        raise ConfigError(f"margin_px must be an integer >= 0 pixels, got {margin_px!r}")
    inside = (m != 0).astype(np.uint8)
    if not inside.any():
        raise ImageError("the mask is empty (no non-zero pixel): there is no contour to sample inside; "
                         "use method 'box' or 'image', or check the segmentation")
    if margin_px > 0:
        r = int(margin_px)
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        inside = cv2.erode(inside, disk)  # default border: the image edge does not erode the mask
        if not inside.any():
            raise ImageError(f"eroding the mask by margin_px={margin_px} leaves no pixel (the object is "
                             "thinner than twice the margin): use a smaller margin_px")
    v, u = np.nonzero(inside)
    return np.column_stack([u, v])


def _region(
    method: str, image_shape: Sequence[int], box: ArrayLike | None, mask: ArrayLike | None, margin_px: int
) -> tuple[range, range] | np.ndarray:
    """The allowed pixels: ``(rows, cols)`` ranges of a rectangle, or ``(M, 2)`` ``(u, v)`` of a mask."""
    h, w = _image_hw(image_shape)
    if method == "image":
        return range(h), range(w)
    if method == "box":
        if box is None:
            raise ConfigError("method 'box' needs box=(x, y, w, h) pixels of the detection")
        return _box_ranges(box, h, w)
    if method == "contour":
        if mask is None:
            raise ConfigError("method 'contour' needs mask=(H, W) instance mask (non-zero = object)")
        return _mask_pixels(mask, h, w, margin_px)
    raise UnknownNameError("sampling method", str(method), SAMPLING_METHODS)


def allowed_pixels(
    method: SamplingMethod,
    image_shape: Sequence[int],
    box: ArrayLike | None = None,
    mask: ArrayLike | None = None,
    margin_px: int = 0,
) -> np.ndarray:
    """All pixels a sampling method may return (Fig. 7 a–c), ``(M, 2)`` int64 ``(u, v)``, row-major order.

    Args: as :func:`sample_grasp_points`.
    """
    region = _region(method, image_shape, box, mask, margin_px)
    if isinstance(region, np.ndarray):
        return region.astype(np.int64)
    rows, cols = region
    v, u = np.meshgrid(np.array(rows), np.array(cols), indexing="ij")
    return np.column_stack([u.ravel(), v.ravel()]).astype(np.int64)


def sample_grasp_points(
    method: SamplingMethod,
    n: int,
    rng: np.random.Generator,
    image_shape: Sequence[int],
    box: ArrayLike | None = None,
    mask: ArrayLike | None = None,
    margin_px: int = 0,
) -> np.ndarray:
    """Grasp positions (patch centres) drawn uniformly over the region of a sampling method (§IV-B).

    Args:
        method: ``"image"`` (method 1, whole image), ``"box"`` (method 2, inside
            ``box``) or ``"contour"`` (method 3, inside ``mask``).
        n: number of points, ``1 … 10000`` (the paper uses 50 … 1000, 200 by default).
        rng: the generator to draw from (same seed, same points).
        image_shape: ``(H, W)`` or ``(H, W, C)`` of the image the patches come from.
        box: ``(x, y, w, h)`` detection box in pixels; needed by ``"box"``, ignored otherwise.
            The part outside the image is not sampled.
        mask: ``(H, W)`` instance mask, non-zero = object; needed by ``"contour"``,
            ignored otherwise.
        margin_px: for ``"contour"``, erode the mask by a disk of this radius
            (integer pixels, >= 0) first, so that points keep that distance from
            the contour (against segmentation noise at the edge).

    Returns:
        ``(n, 2)`` float64 ``(u, v)`` pixel centres (integer-valued).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_SAMPLES:
        raise ConfigError(f"n must be an integer number of points in 1 … {MAX_SAMPLES}, got {n!r}")
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), got {type(rng)}")
    region = _region(method, image_shape, box, mask, margin_px)
    if isinstance(region, np.ndarray):
        return region[rng.integers(0, len(region), size=int(n))].astype(np.float64)
    rows, cols = region  # index the rectangle row-major, as allowed_pixels lists it, without building it
    idx = rng.integers(0, len(rows) * len(cols), size=int(n))
    return np.column_stack([cols.start + idx % len(cols), rows.start + idx // len(cols)]).astype(np.float64)


def crop_patches(image: np.ndarray, points_px: ArrayLike, size_px: int) -> np.ndarray:
    """Square patches centred on pixels, replicating the border where a patch leaves the image.

    Patch ``i`` row ``r``, column ``c`` is the image pixel
    ``(u_i − size//2 + c, v_i − size//2 + r)`` (clamped into the image), so the
    point's own pixel is at ``[i, size//2, size//2]`` for odd and even sizes.
    Points are rounded to the nearest pixel (``floor(x + 0.5)``).

    Args:
        image: ``(H, W)`` or ``(H, W, C)`` image, any dtype.
        points_px: ``(N, 2)`` ``(u, v)`` pixels inside the image (``N`` may be 0).
        size_px: patch side in pixels, >= 1 (the paper's patch is larger than the
            gripper fingertips' footprint, to include context).

    Returns:
        ``(N, size, size, C)`` patches of ``image``'s dtype (``C = 1`` for a 2-D image).
    """
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.ndim != 3 or img.shape[0] == 0 or img.shape[1] == 0 or img.shape[2] == 0:
        raise ImageError(f"image must be (H, W) or (H, W, C) and not empty, got {np.asarray(image).shape}")
    if isinstance(size_px, bool) or not isinstance(size_px, int | np.integer) or size_px < 1:
        raise ConfigError(f"size_px must be an integer >= 1 pixels, got {size_px!r}")
    p = np.asarray(points_px, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
        raise ConfigError(f"points_px must be finite (N, 2) (u, v) pixels, got shape {p.shape}")
    h, w = img.shape[:2]
    uv = np.floor(p + 0.5).astype(np.int64)
    outside = (uv[:, 0] < 0) | (uv[:, 0] >= w) | (uv[:, 1] < 0) | (uv[:, 1] >= h)
    if outside.any():
        i = int(np.argmax(outside))
        raise ImageError(f"point {p[i].tolist()} (row {i}) lies outside the {w} x {h} (W x H) image: "
                         "patch centres must be image pixels")
    offsets = np.arange(int(size_px)) - int(size_px) // 2
    rows = np.clip(uv[:, 1, None] + offsets, 0, h - 1)  # (N, size)
    cols = np.clip(uv[:, 0, None] + offsets, 0, w - 1)
    return img[rows[:, :, None], cols[:, None, :]]
