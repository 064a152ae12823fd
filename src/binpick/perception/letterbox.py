"""Letterboxing: an image of any size scaled, aspect kept, into a fixed network input and padded with
zeros (seed 002 §4.1 pads its 450×650 crops to 656×656), and a network output mapped back to it.

The content is centred; pixel convention ``(u, v) = (column, row)``, sizes ``(width, height)``.
An image whose aspect ratio is the input's fills it exactly (no padding), so letterboxing it is
the plain resize of :func:`binpick.models.predictor.resize_image`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.errors import ImageError

__all__ = ["Letterbox", "letterbox", "letterbox_image", "letterbox_labels", "unletterbox"]


@dataclass(frozen=True)
class Letterbox:
    """Where a ``src_wh`` image lies inside a ``dst_wh`` network input.

    Attributes:
        src_wh: ``(W, H)`` pixels of the image.
        dst_wh: ``(w, h)`` pixels of the network input.
        content_wh: ``(w', h')`` pixels the scaled image covers, ``<= dst_wh``.
        offset_xy: ``(u0, v0)`` input pixel of the content's top-left corner (the padding before it).
    """

    src_wh: tuple[int, int]
    dst_wh: tuple[int, int]
    content_wh: tuple[int, int]
    offset_xy: tuple[int, int]

    @property
    def scale(self) -> float:
        """Input pixels per image pixel (the larger of the two axes' ratios after rounding)."""
        return max(self.content_wh[0] / self.src_wh[0], self.content_wh[1] / self.src_wh[1])


def letterbox(src_wh: tuple[int, int], dst_wh: tuple[int, int]) -> Letterbox:
    """The letterbox of a ``src_wh`` image in a ``dst_wh`` input: scale ``min(w / W, h / H)``, centred."""
    (sw, sh), (dw, dh) = (int(v) for v in src_wh), (int(v) for v in dst_wh)
    if min(sw, sh, dw, dh) < 1:
        raise ImageError(f"letterbox sizes must be positive (width, height) pixels, got {src_wh} into {dst_wh}")
    s = min(dw / sw, dh / sh)
    cw, ch = min(dw, max(1, round(sw * s))), min(dh, max(1, round(sh * s)))
    return Letterbox((sw, sh), (dw, dh), (cw, ch), ((dw - cw) // 2, (dh - ch) // 2))


def _place(scaled: np.ndarray, box: Letterbox) -> np.ndarray:
    (dw, dh), (u0, v0) = box.dst_wh, box.offset_xy
    if scaled.shape[:2] == (dh, dw):
        return scaled
    out = np.zeros((dh, dw, *scaled.shape[2:]), scaled.dtype)
    out[v0:v0 + scaled.shape[0], u0:u0 + scaled.shape[1]] = scaled
    return out


def letterbox_image(rgb: np.ndarray, box: Letterbox) -> np.ndarray:
    """``(H, W, 3)`` uint8 → ``(h, w, 3)`` uint8 of ``box.dst_wh``: INTER_AREA when shrinking, zero padding."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or (rgb.shape[1], rgb.shape[0]) != box.src_wh:
        raise ImageError(f"expected an (H, W, 3) image of {box.src_wh} (W, H), got shape {rgb.shape}")
    shrink = box.content_wh[0] <= box.src_wh[0] and box.content_wh[1] <= box.src_wh[1]
    scaled = rgb if box.content_wh == box.src_wh else cv2.resize(
        rgb, box.content_wh, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    return _place(scaled, box)


def letterbox_labels(labels: np.ndarray, box: Letterbox) -> np.ndarray:
    """``(H, W)`` class or instance ids → ``(h, w)`` of ``box.dst_wh``: nearest neighbour, padding 0."""
    if labels.ndim != 2 or (labels.shape[1], labels.shape[0]) != box.src_wh:
        raise ImageError(f"expected an (H, W) label image of {box.src_wh} (W, H), got shape {labels.shape}")
    scaled = labels if box.content_wh == box.src_wh else cv2.resize(
        labels, box.content_wh, interpolation=cv2.INTER_NEAREST)
    return _place(scaled, box)


def unletterbox(out: np.ndarray, box: Letterbox) -> np.ndarray:
    """A network output ``(h, w[, C])`` float32 of ``box.dst_wh`` → ``(H, W[, C])`` of the image (bilinear):
    the content is cut out of the padding and scaled back."""
    if (out.shape[1], out.shape[0]) != box.dst_wh:
        raise ImageError(f"expected an output of {box.dst_wh} (w, h), got shape {out.shape}")
    (u0, v0), (cw, ch) = box.offset_xy, box.content_wh
    content = np.ascontiguousarray(out[v0:v0 + ch, u0:u0 + cw])
    full = cv2.resize(content, box.src_wh, interpolation=cv2.INTER_LINEAR)
    return full.reshape(box.src_wh[1], box.src_wh[0], *out.shape[2:])
