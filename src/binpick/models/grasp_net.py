"""The self-supervised grasp-angle network of seed 003 §III-B (after Pinto & Gupta 2016).

A patch centred on a candidate grasp position goes through AlexNet's five
convolutions and two fully connected layers to :data:`N_ANGLE_BINS` (18)
outputs: output ``k`` is the logit of "a grasp at attitude ``k · 10°`` at the
patch centre succeeds" (:mod:`binpick.perception.grasp_angles`). The outputs
are 18 independent binary classifiers, not a softmax: a training attempt tried
one angle, so it supervises only that output (:mod:`binpick.training.grasp_task`).

Sizes
-----
The paper: AlexNet's convolutions (96, 256, 384, 384, 256 channels) and fully
connected layers of 4096 and 1024 units; at a 224×224 patch that is
:data:`PAPER_PARAMS` (45.7 M) parameters, 37.8 M of them in the first fully
connected layer. binpick's default keeps the layer pattern and scales the widths
(``conv_widths``, ``fc_widths``, default 24-64-96-96-64 and 512-256 at a 96×96
patch: 508,530 parameters) so that training takes minutes on a 2-core CPU (about
1 CPU-second per 1,000 patches per epoch) and 200 patches infer in 55–90 ms with
onnxruntime on one thread, against 3.3 s for the paper's size
(:func:`grasp_net_param_count` gives the count of any variant).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = [
    "ALEXNET_CONV_WIDTHS",
    "DEFAULT_CONV_WIDTHS",
    "DEFAULT_FC_WIDTHS",
    "DEFAULT_INPUT_SIZE",
    "N_OUTPUTS",
    "PAPER_FC_WIDTHS",
    "PAPER_INPUT_SIZE",
    "PAPER_PARAMS",
    "GraspAngleNet",
    "grasp_net_feature_side",
    "grasp_net_param_count",
]

N_OUTPUTS = 18  # = binpick.perception.grasp_angles.N_ANGLE_BINS (not imported: keep the model torch-only)
ALEXNET_CONV_WIDTHS = (96, 256, 384, 384, 256)
PAPER_FC_WIDTHS = (4096, 1024)
PAPER_INPUT_SIZE = 224
PAPER_PARAMS = 45_713_810  # grasp_net_param_count(PAPER_INPUT_SIZE, ALEXNET_CONV_WIDTHS, PAPER_FC_WIDTHS)
DEFAULT_CONV_WIDTHS = (24, 64, 96, 96, 64)
DEFAULT_FC_WIDTHS = (512, 256)
DEFAULT_INPUT_SIZE = 96

# AlexNet's layer geometry: (kernel, stride, padding) of the convolutions; pools are 3×3, stride 2
_CONVS = ((11, 4, 2), (5, 1, 2), (3, 1, 1), (3, 1, 1), (3, 1, 1))
_POOL_AFTER = (0, 1, 4)  # max-pooling after convolutions 1, 2 and 5


def grasp_net_feature_side(input_size: int) -> int:
    """Side of the last (pooled) feature map for a square ``input_size`` patch (6 at 224, 2 at 96, 1 at 64)."""
    s = int(input_size)
    for i, (k, st, p) in enumerate(_CONVS):
        s = (s + 2 * p - k) // st + 1
        if i in _POOL_AFTER:
            s = (s - 3) // 2 + 1
    return s


def grasp_net_param_count(input_size: int = DEFAULT_INPUT_SIZE, conv_widths: Sequence[int] = DEFAULT_CONV_WIDTHS,
                          fc_widths: Sequence[int] = DEFAULT_FC_WIDTHS, in_channels: int = 3,
                          n_outputs: int = N_OUTPUTS) -> int:
    """Trainable parameters of :class:`GraspAngleNet` with these sizes (closed form)."""
    n, c_in = 0, in_channels
    for (k, _, _), c in zip(_CONVS, conv_widths, strict=True):
        n += c_in * c * k * k + c
        c_in = c
    f_in = int(conv_widths[-1]) * grasp_net_feature_side(input_size) ** 2
    for f in (*fc_widths, n_outputs):
        n += f_in * f + f
        f_in = f
    return n


class GraspAngleNet(nn.Module):
    """Seed 003 Fig. 3 / §III-B: a grasp patch → 18 logits, one binary classifier per 10° attitude.

    Layers (AlexNet, Krizhevsky et al. 2012, without its local response
    normalisation and its two-GPU channel groups, as torchvision's AlexNet):

    * conv 11×11 stride 4 (padding 2) → ReLU → max-pool 3×3 stride 2
    * conv 5×5 (padding 2) → ReLU → max-pool 3×3 stride 2
    * conv 3×3 → ReLU, conv 3×3 → ReLU, conv 3×3 → ReLU → max-pool 3×3 stride 2
    * dropout → FC ``fc_widths[0]`` → ReLU → dropout → FC ``fc_widths[1]`` → ReLU → FC 18 (logits)

    Args:
        input_size: side of the square input patch in pixels, at least 63 (the
            last feature map is then 1×1; 224 → 6×6 as in AlexNet, 96 → 2×2).
        conv_widths: channels of the five convolutions (paper: 96, 256, 384, 384, 256).
        fc_widths: units of the two hidden fully connected layers (paper: 4096, 1024).
        dropout: dropout probability before each hidden fully connected layer (AlexNet: 0.5).
        in_channels: 3 for RGB.
        n_outputs: angle bins (18 = 180° / 10°).

    Shapes: input ``(B, in_channels, S, S)`` float32 in [0, 1]; output ``(B, n_outputs)``
    logits (``sigmoid`` gives the per-angle success probabilities; the Predictor
    returns the logits as they are, ``OUTPUT = "binary_logits"``).
    """

    OUTPUT = "binary_logits"  # independent sigmoids per output; the predictor returns the logits as is
    BENCH_INPUT_SHAPE = (3, DEFAULT_INPUT_SIZE, DEFAULT_INPUT_SIZE)

    def __init__(self, input_size: int = DEFAULT_INPUT_SIZE, conv_widths: Sequence[int] = DEFAULT_CONV_WIDTHS,
                 fc_widths: Sequence[int] = DEFAULT_FC_WIDTHS, dropout: float = 0.5, in_channels: int = 3,
                 n_outputs: int = N_OUTPUTS) -> None:
        super().__init__()
        conv_widths, fc_widths = [int(c) for c in conv_widths], [int(f) for f in fc_widths]
        if len(conv_widths) != 5 or min(conv_widths) < 1:
            raise ValueError(f"conv_widths must be 5 positive channel counts (AlexNet's five convolutions), "
                             f"got {conv_widths}")
        if len(fc_widths) != 2 or min(fc_widths) < 1:
            raise ValueError(f"fc_widths must be 2 positive unit counts (the two hidden layers), got {fc_widths}")
        side = grasp_net_feature_side(input_size)
        if side < 1:
            raise ValueError(f"input_size must be at least 63 px (11x11/4 convolution and three 3x3/2 pools), "
                             f"got {input_size}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout}")
        if n_outputs < 1 or in_channels < 1:
            raise ValueError(f"n_outputs and in_channels must be >= 1, got {n_outputs}, {in_channels}")
        self.config = {"input_size": int(input_size), "conv_widths": conv_widths, "fc_widths": fc_widths,
                       "dropout": float(dropout), "in_channels": int(in_channels), "n_outputs": int(n_outputs)}
        layers: list[nn.Module] = []
        c_in = in_channels
        for i, ((k, st, p), c) in enumerate(zip(_CONVS, conv_widths, strict=True)):
            layers += [nn.Conv2d(c_in, c, k, stride=st, padding=p), nn.ReLU(inplace=True)]
            if i in _POOL_AFTER:
                layers.append(nn.MaxPool2d(3, 2))
            c_in = c
        self.features = nn.Sequential(*layers)
        f1, f2 = fc_widths
        self.classifier = nn.Sequential(
            nn.Dropout(dropout), nn.Linear(c_in * side * side, f1), nn.ReLU(inplace=True),
            nn.Dropout(dropout), nn.Linear(f1, f2), nn.ReLU(inplace=True),
            nn.Linear(f2, n_outputs),
        )

    @property
    def input_shape(self) -> tuple[int, int, int]:
        """``(C, H, W)`` the network was built for."""
        s = self.config["input_size"]
        return (self.config["in_channels"], s, s)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.classifier(torch.flatten(self.features(x), 1))
