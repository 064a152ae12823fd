"""Cross-entropy weights per class from the classes' shares of the training labels.

The class-map kinds (``unet``) weigh pixels by class, ``grasp`` weighs attempts
by outcome; ``TrainConfig.class_weights`` names the rule.
"""

from __future__ import annotations

import numpy as np

__all__ = ["class_weights"]


def class_weights(share: np.ndarray, rule: str) -> np.ndarray:
    """Cross-entropy weight per class from its ``share`` of the training split (``(C,)``, summing to 1:
    pixels of the masks, or attempts by outcome for ``grasp``).

    ``"none"``: all 1 (seed 002's plain categorical cross-entropy). ``"inverse_sqrt"``: ∝ 1/√share,
    ``"inverse"``: ∝ 1/share (every class weighs alike in total), scaled so the pixel-weighted mean is 1;
    a class missing from the training split gets weight 1.
    The thin border classes hold a few per cent of the pixels and the plain loss learns them last.
    """
    if rule == "none":
        return np.ones_like(share, dtype=np.float64)
    s = np.maximum(share, 1e-12)
    w = np.where(share > 0, 1.0 / (s if rule == "inverse" else np.sqrt(s)), 0.0)
    w = w / float((w * share).sum())
    return np.where(share > 0, w, 1.0)
