"""The two networks of seed 000 as image functions: overhead RGB → (m, n); wrist RGB → part probability.

Pre-processing is the predictor's own (:meth:`binpick.models.predictor.Predictor.prepare`),
the same resize and [0, 1] scaling the training data loader uses.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import cv2
import numpy as np

__all__ = ["cfn_locator", "unet_segmenter", "unet_classes", "mn_to_pixel", "Locate", "Segment",
           "Classify"]

Locate = Callable[[np.ndarray], tuple[float, float]]  # (H, W, 3) uint8 RGB → (m, n) ∈ [0, 1]²
Segment = Callable[[np.ndarray], np.ndarray]  # (H, W, 3) uint8 RGB → (H, W) float32 part probability
Classify = Callable[[np.ndarray], np.ndarray]  # (H, W, 3) uint8 RGB → (H, W) uint8 class ids


class _Model(Protocol):
    def prepare(self, images: np.ndarray) -> np.ndarray: ...
    def __call__(self, x: np.ndarray) -> np.ndarray: ...


def cfn_locator(model: _Model) -> Locate:
    """Seed 000 §3.2: the CFN's two sigmoid outputs are the paste point ``(m, n)``."""

    def locate(rgb: np.ndarray) -> tuple[float, float]:
        m, n = np.asarray(model(model.prepare(rgb)), np.float64).reshape(-1)[:2]
        return float(m), float(n)

    return locate


def unet_segmenter(model: _Model, threshold: float | None = None) -> Segment:
    """Seed 000 §3.3: softmax over classes; the part probability is 1 − P(background), at full size.

    ``threshold`` is the model's operating cut on that raw output (chosen on its validation split,
    :func:`binpick.training.tasks.foreground_metrics`; for an older model the balanced loss's α, the cut
    that undoes the loss's weighting). The output is shifted in odds so that the cut lands on 0.5,
    ``(p/t) / (p/t + (1 − p)/(1 − t))``, and every consumer can threshold at 0.5.
    """

    def segment(rgb: np.ndarray) -> np.ndarray:
        probs = np.asarray(model(model.prepare(rgb)), np.float32)[0]
        p = 1.0 - probs[0]
        if threshold is not None and 0.0 < threshold < 1.0:
            p = (p / threshold) / (p / threshold + (1.0 - p) / (1.0 - threshold))
        return cv2.resize(p, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_LINEAR)

    return segment


def unet_classes(model: _Model) -> Classify:
    """Seed 002 §4: per-pixel class ids at the input image's size.

    The class probabilities are resized (bilinear) to the image before the argmax,
    so outlines fall between the network's coarser pixels instead of on them.
    """

    def classify(rgb: np.ndarray) -> np.ndarray:
        probs = np.asarray(model(model.prepare(rgb)), np.float32)[0].transpose(1, 2, 0)
        full = cv2.resize(probs, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_LINEAR)
        return full.reshape(rgb.shape[0], rgb.shape[1], -1).argmax(axis=2).astype(np.uint8)

    return classify


def mn_to_pixel(mn: tuple[float, float], width: int, height: int) -> np.ndarray:
    """Series-1 label ``(m, n)`` → pixel ``(u, v)`` of a ``width × height`` image (inverse of the synthesis)."""
    return np.array([mn[0] * width - 0.5, mn[1] * height - 0.5])
