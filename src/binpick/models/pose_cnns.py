"""The CNNs of seed 001: the normal and position regressors (§4.2) and the occlusion classifier (§4.3)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["NormalCNN", "OcclusionCNN", "PoseCNN", "PositionCNN"]


def _features(in_channels: int, filters: Sequence[int], kernel_size: int) -> nn.Sequential:
    """Per stage: a ``kernel_size`` 'same' convolution, ReLU, 2×2 max-pooling (stride 2)."""
    layers: list[nn.Module] = []
    c_in = in_channels
    for c_out in filters:
        layers += [nn.Conv2d(c_in, c_out, kernel_size, padding=kernel_size // 2), nn.ReLU(inplace=True),
                   nn.MaxPool2d(2, 2)]
        c_in = c_out
    return nn.Sequential(*layers)


def _check(input_size: int, stages: int, filters: Sequence[int], kernel_size: int, dropout: float) -> None:
    if len(filters) != stages or min(filters) < 1:
        raise ValueError(f"filters must be {stages} positive channel counts, got {list(filters)}")
    if input_size < 2**stages or input_size % 2**stages:
        raise ValueError(f"input_size must be a multiple of {2**stages} ({stages} 2x2 pools), got {input_size}")
    if kernel_size < 1 or kernel_size % 2 == 0:
        raise ValueError(f"kernel_size must be odd and positive ('same' padding), got {kernel_size}")
    if not 0.0 <= dropout < 1.0:
        raise ValueError(f"dropout must be in [0, 1), got {dropout}")


class PoseCNN(nn.Module):
    """Seed 001 Figs. 4.5 / 4.6: a 64×64 patch → 3 regressed values (the normal, or the position coefficients).

    Three stages of convolution → ReLU → 2×2 max-pooling (the thesis: "so many
    max pool layers … to minimize the number of parameters"), a fully connected
    ReLU layer of ``hidden_units``, dropout (0.5 in the thesis) and the fully
    connected output layer with ``out_dim`` (3) units; no activation on the
    output. The figures' layer sizes are not legible in the seed; ``filters``,
    ``kernel_size`` and the hidden layer are binpick's choice. The hidden layer
    matters: with the convolution features wired (through dropout 0.5) straight
    to the 3 outputs the normal CNN underfits (18° mean error after 5 epochs on
    the 1,726-sample capture, against 9° with 256 hidden units; ``hidden_units=0``
    builds that variant).

    The output is ``raw · out_scale + out_offset`` (fixed, per output; default
    the identity): the position task sets them to the training labels' spread
    and mean, so the layer learns values of order 1 while the saved model and
    its ONNX export give the coefficients in their units.

    Args:
        input_size: side of the square input, a multiple of 8.
        out_dim: outputs (3).
        filters: channels of the three convolutions.
        kernel_size: odd convolution size.
        dropout: dropout probability before the fully connected layer (thesis: 0.5).
        in_channels: 3 for RGB.
        out_offset, out_scale: ``out_dim`` values each, or None (0 and 1).
        hidden_units: units of the hidden fully connected layer (0: none).

    Shapes: input ``(B, in_channels, S, S)`` float32 in [0, 1]; output ``(B, out_dim)`` float32.
    """

    OUTPUT = "raw"  # regression values; the predictor returns them as is

    def __init__(self, input_size: int = 64, out_dim: int = 3, filters: Sequence[int] = (16, 32, 64),
                 kernel_size: int = 5, dropout: float = 0.5, in_channels: int = 3,
                 out_offset: Sequence[float] | None = None, out_scale: Sequence[float] | None = None,
                 hidden_units: int = 256) -> None:
        super().__init__()
        _check(input_size, 3, filters, kernel_size, dropout)
        if hidden_units < 0:
            raise ValueError(f"hidden_units must be >= 0 (0: no hidden layer), got {hidden_units}")
        offset = [0.0] * out_dim if out_offset is None else [float(v) for v in out_offset]
        scale = [1.0] * out_dim if out_scale is None else [float(v) for v in out_scale]
        if out_dim < 1 or len(offset) != out_dim or len(scale) != out_dim or min(scale) <= 0:
            raise ValueError(f"out_offset and out_scale need {out_dim} values (scales > 0), got {offset}, {scale}")
        self.config = {"input_size": int(input_size), "out_dim": int(out_dim), "filters": [int(f) for f in filters],
                       "kernel_size": int(kernel_size), "dropout": float(dropout), "in_channels": int(in_channels),
                       "out_offset": offset, "out_scale": scale, "hidden_units": int(hidden_units)}
        self.features = _features(in_channels, filters, kernel_size)
        flat = int(filters[-1]) * (input_size // 8) ** 2
        hidden: list[nn.Module] = [nn.Linear(flat, hidden_units), nn.ReLU(inplace=True)] if hidden_units else []
        self.hidden = nn.Sequential(*hidden)
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hidden_units or flat, out_dim)
        self.register_buffer("out_offset", torch.tensor(offset, dtype=torch.float32), persistent=False)
        self.register_buffer("out_scale", torch.tensor(scale, dtype=torch.float32), persistent=False)

    @property
    def input_shape(self) -> tuple[int, int, int]:
        """``(C, H, W)`` the network was built for."""
        s = self.config["input_size"]
        return (self.config["in_channels"], s, s)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        raw = self.head(self.dropout(self.hidden(torch.flatten(self.features(x), 1))))
        return raw * self.out_scale + self.out_offset


class NormalCNN(PoseCNN):
    """§4.2.1: patch → the part normal ``(n_x, n_y, n_z)`` (not normalised; MSE), in the box's ray frame
    (see :mod:`binpick.perception.pose_estimate`)."""


class PositionCNN(PoseCNN):
    """§4.2.2: patch → ``(k_d m·px, x_bo / w_b, y_bo / h_b)`` (see :mod:`binpick.perception.pose_estimate`)."""


class OcclusionCNN(nn.Module):
    """Seed 001 Fig. 4.11: the 32×32 patch between two close detections (A left) → logits of left / right / same.

    Two stages of convolution → ReLU → 2×2 max-pooling, dropout (0.5), one fully
    connected layer with ``n_classes`` (3) units (eq 4.22); softmax in the loss
    and the predictor; the largest is the answer.

    Args:
        input_size: side of the square input, a multiple of 4.
        n_classes: 3 (``OCCLUSION_LABELS`` order: left, right, same).
        filters: channels of the two convolutions.
        kernel_size: odd convolution size.
        dropout: dropout probability before the fully connected layer.
        in_channels: 3 for RGB.

    Shapes: input ``(B, in_channels, S, S)`` float32 in [0, 1]; output ``(B, n_classes)`` logits.
    """

    OUTPUT = "logits"

    def __init__(self, input_size: int = 32, n_classes: int = 3, filters: Sequence[int] = (32, 64),
                 kernel_size: int = 5, dropout: float = 0.5, in_channels: int = 3) -> None:
        super().__init__()
        _check(input_size, 2, filters, kernel_size, dropout)
        if n_classes < 2:
            raise ValueError(f"n_classes must be >= 2, got {n_classes}")
        self.config = {"input_size": int(input_size), "n_classes": int(n_classes), "filters": [int(f) for f in filters],
                       "kernel_size": int(kernel_size), "dropout": float(dropout), "in_channels": int(in_channels)}
        self.features = _features(in_channels, filters, kernel_size)
        side = input_size // 4
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(int(filters[-1]) * side * side, n_classes)

    @property
    def input_shape(self) -> tuple[int, int, int]:
        """``(C, H, W)`` the network was built for."""
        s = self.config["input_size"]
        return (self.config["in_channels"], s, s)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.dropout(torch.flatten(self.features(x), 1)))
