"""Exposure normalisation: a network's first step that scales each image to one mean level.

The cell's weak light dims the whole scene about five times, and the random light of
seed 000's dataset C/D changes it by as much; a small network trained on photos under a
few lights does not carry over. Scaling every image (training and inference alike) to
a fixed mean level first takes a global gain out of the problem, the way a camera's
auto-exposure does. Inside the model, so the ONNX graph and every caller get it.
"""

from __future__ import annotations

import torch

__all__ = ["EXPOSURE_MEAN", "normalize_exposure"]

EXPOSURE_MEAN = 0.2  # the mean level of a strong-light cell image in [0, 1] (about 50 DN)


def normalize_exposure(x: torch.Tensor, target: float = EXPOSURE_MEAN, eps: float = 1e-3) -> torch.Tensor:
    """``(B, C, H, W)`` images in [0, 1] → the same images times ``target / mean(image)`` (per image).

    An all-black image stays black (the mean is floored at ``eps``).
    """
    if x.ndim != 4:
        raise ValueError(f"expected (B, C, H, W) images, got shape {tuple(x.shape)}")
    return x * (target / x.mean(dim=(1, 2, 3), keepdim=True).clamp_min(eps))
