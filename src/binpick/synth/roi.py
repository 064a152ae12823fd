"""Cutting a part out of its photo: the region of interest (ROI) as an RGBA image.

The paper takes "an image for every type of workpiece and extracts the region
of interest that only includes workpiece and excludes background parts". Here
the part is photographed on the scene and the same scene is photographed
without it; the part is where the two differ (deterministically: OpenCV's RNG
is seeded before GrabCut):

1. both photos are blurred slightly and the background is scaled per channel
   by the median photo/background ratio (a global lighting change of a few %);
2. the difference is the largest absolute channel difference in CIE Lab
   (ΔL, Δa, Δb in Lab units, L in 0–100);
3. it is thresholded (half the Otsu level, kept within ``min_diff``–20 Lab
   units), opened, closed; the largest component is kept and its holes filled;
4. GrabCut refines the edge, started from that mask (sure part inside, sure
   background outside, "probable" in a band around the edge).

Images are RGB / RGBA ``uint8`` arrays, ``(H, W, 3)`` / ``(H, W, 4)``; alpha is
the part mask (255 part, 0 elsewhere). Files are read with OpenCV (BGR on disk).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from binpick.errors import ImageError
from binpick.perception.blobs import fill_holes, largest_component

__all__ = ["segment_part", "cutout_from_mask", "extract_roi", "load_cutout", "extract_roi_from_files"]

_MIN_PART_FRACTION = 2e-4  # a part covers at least this fraction of the image
_MAX_PART_FRACTION = 0.9
_MAX_THRESHOLD = 20.0  # Lab units: a larger difference is never a lighting change


def _check_rgb(img: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3 or min(a.shape[:2]) < 8:
        raise ImageError(f"{name} must be an (H, W, 3) uint8 RGB image of at least 8x8, got {a.shape} {a.dtype}")
    return np.ascontiguousarray(a)


def _has_real_alpha(img: np.ndarray) -> bool:
    return img.ndim == 3 and img.shape[2] == 4 and bool(np.any(img[..., 3] != 255))


def _lab(rgb: np.ndarray) -> np.ndarray:
    """CIE Lab (L 0–100) of an RGB image with values 0–255 (any dtype)."""
    return cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)


def _difference(photo: np.ndarray, background: np.ndarray) -> np.ndarray:
    """``(H, W)`` float32 max |Lab channel difference| after blur and gain matching."""
    p = cv2.GaussianBlur(photo, (5, 5), 1.2).astype(np.float32)
    b = cv2.GaussianBlur(background, (5, 5), 1.2).astype(np.float32)
    gain = np.median(p.reshape(-1, 3) / np.maximum(b.reshape(-1, 3), 1.0), axis=0)
    return np.max(np.abs(_lab(p) - _lab(b * gain)), axis=2)


def _clean(mask: np.ndarray, k: int) -> np.ndarray:
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)))
    return fill_holes(largest_component(m.astype(bool)))


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 1.0


def _grabcut(photo: np.ndarray, mask: np.ndarray, iterations: int) -> np.ndarray:
    """Refine ``mask`` with GrabCut inside a band around its edge (keeps ``mask`` if GrabCut runs away)."""
    area = np.count_nonzero(mask)
    band = int(np.clip(round(0.03 * np.sqrt(area)), 2, 10))
    ys, xs = np.nonzero(mask)
    pad = 2 * band + 4
    y0, y1 = max(0, ys.min() - pad), min(mask.shape[0], ys.max() + 1 + pad)
    x0, x1 = max(0, xs.min() - pad), min(mask.shape[1], xs.max() + 1 + pad)
    m = mask[y0:y1, x0:x1].astype(np.uint8)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band + 1, 2 * band + 1))
    sure_fg, maybe = cv2.erode(m, kernel).astype(bool), cv2.dilate(m, kernel).astype(bool)
    gc = np.full(m.shape, cv2.GC_BGD, np.uint8)
    gc[maybe] = cv2.GC_PR_BGD
    gc[m.astype(bool)] = cv2.GC_PR_FGD
    gc[sure_fg] = cv2.GC_FGD
    if not np.any(gc == cv2.GC_BGD) and not np.any(gc == cv2.GC_PR_BGD):
        return mask
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    crop = np.ascontiguousarray(photo[y0:y1, x0:x1, ::-1])  # OpenCV wants BGR
    cv2.setRNGSeed(0)  # GrabCut's k-means draws from OpenCV's RNG: same photos, same mask
    try:
        cv2.grabCut(crop, gc, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return mask
    out = np.zeros(mask.shape, dtype=bool)
    out[y0:y1, x0:x1] = (gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD)
    out = fill_holes(largest_component(out))
    return out if _iou(out, mask) >= 0.8 else mask


def _segment(photo: np.ndarray, background: np.ndarray, photo_name: str, background_name: str,
             min_diff: float, grabcut_iterations: int) -> np.ndarray:
    photo, background = _check_rgb(photo, photo_name), _check_rgb(background, background_name)
    if photo.shape != background.shape:
        raise ImageError(f"{photo_name} is {photo.shape[1]}x{photo.shape[0]} but {background_name} is "
                         f"{background.shape[1]}x{background.shape[0]}; photograph both with the same camera and size")
    diff = _difference(photo, background)
    d8 = np.clip(diff * 2.0, 0, 255).astype(np.uint8)  # half Lab units per grey level
    otsu, _ = cv2.threshold(d8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    raw = diff > min(max(min_diff, otsu / 2.0), max(min_diff, _MAX_THRESHOLD))
    h, w = diff.shape
    min_area = max(16, int(_MIN_PART_FRACTION * h * w))
    if np.count_nonzero(raw) < min_area:
        raise ImageError(f"no part found: {photo_name} differs from {background_name} by at most "
                         f"{float(diff.max()):.1f} Lab units; put the part in view, or use the background "
                         "of this scene")
    k = int(np.clip(round(min(h, w) / 200), 1, 4)) * 2 + 1
    mask = _clean(raw, k)
    if np.count_nonzero(mask) < min_area:
        raise ImageError(f"no part found: {photo_name} differs from {background_name} only in specks; "
                         "put the part in view, or use the background of this scene")
    if grabcut_iterations > 0:
        mask = _grabcut(photo, mask, grabcut_iterations)
    ys, xs = np.nonzero(mask)
    touches_all = ys.min() == 0 and xs.min() == 0 and ys.max() == h - 1 and xs.max() == w - 1
    if touches_all or np.count_nonzero(mask) > _MAX_PART_FRACTION * h * w:
        raise ImageError(f"the part fills the whole of {photo_name}: {background_name} does not match the scene "
                         "(camera moved, other lighting?) or the part is too close; retake both photos")
    return mask


def segment_part(part_photo_rgb: np.ndarray, background_rgb: np.ndarray, min_diff: float = 8.0,
                 grabcut_iterations: int = 3) -> np.ndarray:
    """The part's mask at full image size (steps 1–4 of the module docstring).

    Args:
        part_photo_rgb: ``(H, W, 3)`` uint8 RGB photo with the part.
        background_rgb: ``(H, W, 3)`` uint8 RGB photo of the same scene without it.
        min_diff: smallest Lab difference counted as the part (Lab units).
        grabcut_iterations: GrabCut iterations (0 skips the refinement).

    Returns:
        ``(H, W)`` bool mask, one component without holes.

    Raises:
        ImageError: wrong shapes, sizes differ, no part found, or the "part" fills the image.
    """
    return _segment(part_photo_rgb, background_rgb, "part photo", "background photo", min_diff, grabcut_iterations)


def cutout_from_mask(photo_rgb: np.ndarray, mask: np.ndarray, margin_px: int = 4) -> np.ndarray:
    """RGBA crop of ``photo_rgb`` to the mask's bounding box plus ``margin_px`` (clipped at the image edge).

    Returns:
        ``(H', W', 4)`` uint8 RGBA; alpha is 255 on the mask, 0 elsewhere.
    """
    photo_rgb = _check_rgb(photo_rgb, "photo")
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != photo_rgb.shape[:2] or not mask.any():
        raise ImageError(f"mask must be a non-empty (H, W) = {photo_rgb.shape[:2]} array, got {mask.shape}")
    ys, xs = np.nonzero(mask)
    y0, y1 = max(0, ys.min() - margin_px), min(mask.shape[0], ys.max() + 1 + margin_px)
    x0, x1 = max(0, xs.min() - margin_px), min(mask.shape[1], xs.max() + 1 + margin_px)
    alpha = np.where(mask[y0:y1, x0:x1], 255, 0).astype(np.uint8)
    return np.ascontiguousarray(np.dstack([photo_rgb[y0:y1, x0:x1], alpha]))


def extract_roi(part_photo_rgb: np.ndarray, background_rgb: np.ndarray, margin_px: int = 4) -> np.ndarray:
    """The part cut out of its photo: RGBA cropped to the part (+ ``margin_px``), alpha = mask.

    An ``(H, W, 4)`` photo whose alpha is not all 255 is already a cut-out and is
    returned as it is; a fully opaque alpha is dropped.

    Args:
        part_photo_rgb: ``(H, W, 3)`` (or RGBA) uint8 photo with the part.
        background_rgb: ``(H, W, 3)`` uint8 photo of the same scene without it.
        margin_px: border kept around the part's bounding box, pixels.

    Returns:
        ``(H', W', 4)`` uint8 RGBA. The full-size mask is :func:`segment_part`'s.
    """
    photo = np.asarray(part_photo_rgb)
    if _has_real_alpha(photo) and photo.dtype == np.uint8:
        return photo
    if photo.ndim == 3 and photo.shape[2] == 4:
        photo = photo[..., :3]
    return cutout_from_mask(photo, segment_part(photo, background_rgb), margin_px)


def _read(path: Path, flags: int) -> np.ndarray:
    if not path.is_file():
        raise ImageError(f"cannot read {path}: no such file; check the path")
    img = cv2.imread(str(path), flags)
    if img is None or img.size == 0:
        raise ImageError(f"cannot read {path}: not an image OpenCV can decode; give a PNG or JPEG")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.dtype != np.uint8:
        raise ImageError(f"cannot use {path}: {img.dtype} pixels; save it as 8-bit PNG or JPEG")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return img


def _bgr_to_rgb_any(img: np.ndarray) -> np.ndarray:
    code = cv2.COLOR_BGRA2RGBA if img.shape[2] == 4 else cv2.COLOR_BGR2RGB
    return cv2.cvtColor(img, code)


def load_cutout(path: str | os.PathLike) -> np.ndarray:
    """An RGBA cut-out PNG as it is (not cropped, alpha untouched).

    Returns:
        ``(H, W, 4)`` uint8 RGBA.

    Raises:
        ImageError: unreadable, or it has no alpha channel / an all-opaque one.
    """
    path = Path(path)
    img = _bgr_to_rgb_any(_read(path, cv2.IMREAD_UNCHANGED))
    if not _has_real_alpha(img):
        what = "an all-opaque alpha channel" if img.shape[2] == 4 else "no alpha channel"
        raise ImageError(f"{path} has {what}, so it is not a cut-out; "
                         "save it with transparency, or pass a background photo to extract the part")
    return img


def extract_roi_from_files(part_path: str | os.PathLike, background_path: str | os.PathLike | None = None,
                           margin_px: int = 4) -> np.ndarray:
    """:func:`extract_roi` on files; a part PNG that already has transparency is returned as it is.

    Args:
        part_path: photo of the part (or an RGBA cut-out PNG).
        background_path: photo of the same scene without the part (not needed for a cut-out).
        margin_px: border kept around the part's bounding box, pixels.

    Returns:
        ``(H', W', 4)`` uint8 RGBA.

    Raises:
        ImageError: a file is unreadable, the sizes differ, no part is found, or
            the "part" fills the whole image.
    """
    part_path = Path(part_path)
    img = _bgr_to_rgb_any(_read(part_path, cv2.IMREAD_UNCHANGED))
    if _has_real_alpha(img):
        return img
    if background_path is None:
        raise ImageError(f"{part_path} has no transparency; pass the background photo (same scene without the part)")
    background_path = Path(background_path)
    bg = _bgr_to_rgb_any(_read(background_path, cv2.IMREAD_COLOR))
    mask = _segment(img[..., :3], bg, str(part_path), str(background_path), 8.0, 3)
    return cutout_from_mask(np.ascontiguousarray(img[..., :3]), mask, margin_px)
