"""The two networks of seed 000 as image functions: overhead RGB → (m, n); wrist RGB → part probability.

Pre-processing is the predictor's own (:meth:`binpick.models.predictor.Predictor.prepare`),
the same resize and [0, 1] scaling the training data loader uses.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import cv2
import numpy as np

__all__ = ["cfn_locator", "unet_segmenter", "unet_classes", "auto_exposure", "mn_to_pixel", "Locate", "Segment",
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


def auto_exposure(rgb: np.ndarray, target_mean: float, max_gain: float = 4.0) -> np.ndarray:
    """``rgb`` scaled so that its mean level reaches ``target_mean`` (never darkened, gain ≤ ``max_gain``).

    What a camera's auto-exposure does: the networks were trained on photos under the session's
    lights, and a much darker scene (weak light) would otherwise hide the parts from them.
    """
    mean = float(rgb.mean())
    gain = min(max(target_mean / max(mean, 1.0), 1.0), max_gain)
    if gain <= 1.05:
        return rgb
    return np.clip(rgb.astype(np.float32) * gain, 0, 255).astype(np.uint8)


def unet_segmenter(model: _Model, alpha: float | None = None, target_mean: float | None = None) -> Segment:
    """Seed 000 §3.3: softmax over classes; the part probability is 1 − P(background), at full size.

    ``alpha`` is the object weight of the balanced loss (eq 18) the model was trained with. That
    loss weights object pixels α and background 1 − α, so the raw output over-states the part; it
    is mapped back to an unweighted probability, ``(p/α) / (p/α + (1 − p)/(1 − α))``.
    ``target_mean`` applies :func:`auto_exposure` first.
    """

    def segment(rgb: np.ndarray) -> np.ndarray:
        if target_mean is not None:
            rgb = auto_exposure(rgb, target_mean)
        probs = np.asarray(model(model.prepare(rgb)), np.float32)[0]
        p = 1.0 - probs[0]
        if alpha is not None and 0.0 < alpha < 1.0:
            p = (p / alpha) / (p / alpha + (1.0 - p) / (1.0 - alpha))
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
