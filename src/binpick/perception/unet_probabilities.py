"""Seed 002's U-Net on an image of any size: per-pixel class probabilities at the image's own size.

The image is brought to the network's input either stretched (``"stretch"``, the plain resize
:func:`binpick.perception.networks.unet_classes` uses) or letterboxed (``"letterbox"``, aspect kept,
zero padding, :mod:`binpick.perception.letterbox`), as the model was trained; the probabilities
are mapped back (bilinear) before any argmax, so outlines fall between the network's coarser pixels.
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np

from binpick.errors import ImageError, UnknownNameError
from binpick.models.predictor import to_input
from binpick.perception.letterbox import letterbox, letterbox_image, unletterbox

__all__ = ["RESIZE_MODES", "class_probabilities"]

RESIZE_MODES = ("stretch", "letterbox")


class _Model(Protocol):
    @property
    def input_size(self) -> tuple[int, int] | None: ...
    def __call__(self, x: np.ndarray) -> np.ndarray: ...


def class_probabilities(model: _Model, rgb: np.ndarray, resize: str = "letterbox") -> np.ndarray:
    """``(H, W, C)`` float32 class probabilities (softmax over C) of an ``(H, W, 3)`` uint8 RGB image.

    Args:
        model: a loaded U-Net (:class:`binpick.models.predictor.Predictor`) with an ``input_size``.
        resize: ``"letterbox"`` or ``"stretch"``, the way the model saw its training images.
    """
    if resize not in RESIZE_MODES:
        raise UnknownNameError("resize mode", resize, RESIZE_MODES)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ImageError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.dtype} {rgb.shape}")
    size = model.input_size
    if size is None:
        raise ImageError("the model does not record its input size (model.json input_shape): train it again")
    h, w = rgb.shape[:2]
    if resize == "letterbox":
        box = letterbox((w, h), size)
        probs = np.asarray(model(to_input(letterbox_image(rgb, box))), np.float32)[0].transpose(1, 2, 0)
        return unletterbox(probs, box).reshape(h, w, -1)
    probs = np.asarray(model(to_input(rgb, size)), np.float32)[0].transpose(1, 2, 0)
    return cv2.resize(probs, (w, h), interpolation=cv2.INTER_LINEAR).reshape(h, w, -1)
