"""The two networks of seed 000 as image functions: overhead RGB → (m, n); wrist RGB → part probability.

Pre-processing is the predictor's own (:meth:`binpick.models.predictor.Predictor.prepare`),
the same resize and [0, 1] scaling the training data loader uses.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import cv2
import numpy as np

__all__ = ["cfn_locator", "unet_segmenter", "mn_to_pixel", "Locate", "Segment"]

Locate = Callable[[np.ndarray], tuple[float, float]]  # (H, W, 3) uint8 RGB → (m, n) ∈ [0, 1]²
Segment = Callable[[np.ndarray], np.ndarray]  # (H, W, 3) uint8 RGB → (H, W) float32 part probability


class _Model(Protocol):
    def prepare(self, images: np.ndarray) -> np.ndarray: ...
    def __call__(self, x: np.ndarray) -> np.ndarray: ...


def cfn_locator(model: _Model) -> Locate:
    """Seed 000 §3.2: the CFN's two sigmoid outputs are the paste point ``(m, n)``."""

    def locate(rgb: np.ndarray) -> tuple[float, float]:
        m, n = np.asarray(model(model.prepare(rgb)), np.float64).reshape(-1)[:2]
        return float(m), float(n)

    return locate


def unet_segmenter(model: _Model, alpha: float | None = None) -> Segment:
    """Seed 000 §3.3: softmax over classes; the part probability is 1 − P(background), at full size.

    ``alpha`` is the object weight of the balanced loss (eq 18) the model was trained with. That
    loss weights object pixels α and background 1 − α, so the raw output over-states the part; it
    is mapped back to an unweighted probability, ``(p/α) / (p/α + (1 − p)/(1 − α))``.
    """

    def segment(rgb: np.ndarray) -> np.ndarray:
        probs = np.asarray(model(model.prepare(rgb)), np.float32)[0]
        p = 1.0 - probs[0]
        if alpha is not None and 0.0 < alpha < 1.0:
            p = (p / alpha) / (p / alpha + (1.0 - p) / (1.0 - alpha))
        return cv2.resize(p, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_LINEAR)

    return segment


def mn_to_pixel(mn: tuple[float, float], width: int, height: int) -> np.ndarray:
    """Series-1 label ``(m, n)`` → pixel ``(u, v)`` of a ``width × height`` image (inverse of the synthesis)."""
    return np.array([mn[0] * width - 0.5, mn[1] * height - 0.5])
