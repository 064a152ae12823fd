"""The first-level locator: the convolution-flattened network (CFN) of seed 000 §3.2."""

from __future__ import annotations

import torch
from torch import nn

from binpick.models.exposure import normalize_exposure

__all__ = ["CFNLocator", "cfn_param_count"]


class CFNLocator(nn.Module):
    """CFN: image → paste point ``(m, n)`` in [0, 1]² (seed 000 §3.2, eq 13–14).

    Architecture, as the paper's text describes it: three 3×3 stride-1 'same'
    convolutions with 8, 16 and 32 filters, each followed by LeakyReLU 0.1
    (eq 13) and a 4×4 max-pool with stride 4; flatten; one linear layer to 2
    outputs; sigmoid. ``m`` and ``n`` times the image width and height give the
    part's pixel position.

    Parameter count discrepancy: the paper states 105,499 trainable parameters,
    but the layers its text describes have, at 256×256 input,
    224 + 1,168 + 4,640 (convolutions) + 1,026 (linear 512 → 2) = **7,058**
    (:func:`cfn_param_count`). No reading of the text we tried reproduces
    105,499, so the text is implemented and the count printed in the paper is
    taken to describe another variant (Figure 4 is not legible in the seed).

    Args:
        input_size: side of the square input in pixels (paper: 256); must be a
            multiple of 64 so the three 4×4 pools divide it exactly. The linear
            layer's size follows: ``32 · (input_size / 64)²`` inputs.
        in_channels: 3 for RGB.
        exposure_norm: scale each image to a fixed mean level first
            (:func:`binpick.models.exposure.normalize_exposure`; beyond the paper, off by default).

    Shapes: input ``(B, in_channels, S, S)`` float32 in [0, 1]; output ``(B, 2)``
    float32 in [0, 1], columns ``(m, n)`` = (x / width, y / height).
    """

    OUTPUT = "unit_point"  # sigmoid output (m, n); the predictor returns it as is

    def __init__(self, input_size: int = 256, in_channels: int = 3, exposure_norm: bool = False) -> None:
        super().__init__()
        if input_size < 64 or input_size % 64:
            raise ValueError(f"CFN input_size must be a multiple of 64 (three 4x4 pools), got {input_size}")
        self.config = {"input_size": int(input_size), "in_channels": int(in_channels),
                       "exposure_norm": bool(exposure_norm)}
        layers: list[nn.Module] = []
        c_in = in_channels
        for c_out in (8, 16, 32):
            # pool before the activation: LeakyReLU is increasing, so max-pool and it commute and the
            # result is the paper's conv → LeakyReLU → pool, with 16× fewer activations to compute
            layers += [nn.Conv2d(c_in, c_out, 3, stride=1, padding=1), nn.MaxPool2d(4, 4), nn.LeakyReLU(0.1)]
            c_in = c_out
        self.features = nn.Sequential(*layers)
        side = input_size // 64
        self.head = nn.Linear(32 * side * side, 2)

    @property
    def input_shape(self) -> tuple[int, int, int]:
        """``(C, H, W)`` the network was built for."""
        s = self.config["input_size"]
        return (self.config["in_channels"], s, s)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.config["exposure_norm"]:
            x = normalize_exposure(x)
        return torch.sigmoid(self.head(torch.flatten(self.features(x), 1)))


def cfn_param_count(input_size: int = 256, in_channels: int = 3) -> int:
    """Trainable parameters of :class:`CFNLocator` (7,058 at 256×256 RGB)."""
    convs = sum(ci * co * 9 + co for ci, co in ((in_channels, 8), (8, 16), (16, 32)))
    return convs + 32 * (input_size // 64) ** 2 * 2 + 2
