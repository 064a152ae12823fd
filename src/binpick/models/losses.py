"""Losses of seed 000: MSE for the locator (eq 14), balanced cross-entropy for the segmenter (eq 16–18)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["alpha_from_areas", "balanced_cross_entropy", "mse_loss"]


def mse_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Eq (14): ``L = 1/N Σ (Y_i − f_i(X))²`` over every output value. ``pred``, ``target``: ``(B, 2)``."""
    return F.mse_loss(pred, target)


def alpha_from_areas(object_area: float, background_area: float) -> float:
    """Eq (18): ``α = w_back·h_back / (w_obj·h_obj + w_back·h_back)``.

    ``object_area`` is ``w_obj·h_obj`` (the part's area in the image, px²) and
    ``background_area`` is ``w_back·h_back`` (the whole background image, px²),
    as in eq (1) where ``w_back, h_back`` size the background image. α lies in
    [0.5, 1] and weights the (rarer) object pixels; 1 − α weights the background.
    """
    if object_area < 0 or background_area <= 0:
        raise ValueError(f"areas must be object >= 0 and background > 0, got {object_area}, {background_area}")
    return float(background_area / (object_area + background_area))


def balanced_cross_entropy(logits: torch.Tensor, target: torch.Tensor, alpha: float) -> torch.Tensor:
    """Balanced cross-entropy, eq (16)–(17), averaged over pixels.

    For two classes, with ``ŷ = softmax(logits)[:, 1]`` (eq 15) and ``y ∈ {0, 1}``::

        L = −1/N Σ_i [ α · y⁽ⁱ⁾ · log ŷ⁽ⁱ⁾ + (1 − α) · (1 − y⁽ⁱ⁾) · log(1 − ŷ⁽ⁱ⁾) ]

    over the N = B·H·W pixels (the paper's Σ, divided by N so the learning rate
    does not depend on the image size). With more classes every object pixel
    (class c ≥ 1) contributes ``α · log p_c`` and every background pixel
    ``(1 − α) · log p_0``, which is eq (16) again when there are two classes.

    Args:
        logits: ``(B, C, H, W)`` raw scores.
        target: ``(B, H, W)`` int64 class ids, 0 = background.
        alpha: weight of object pixels, e.g. :func:`alpha_from_areas`.

    Returns:
        Scalar loss tensor.
    """
    logp = F.log_softmax(logits, dim=1)
    logp_true = logp.gather(1, target.unsqueeze(1)).squeeze(1)  # (B, H, W)
    weight = torch.where(target > 0, alpha, 1.0 - alpha).to(logp_true.dtype)
    return -(weight * logp_true).mean()
