"""The U-Net of Ronneberger et al. as seed 002 §4.1 uses it: 5 surface/border classes on the overhead image."""

from __future__ import annotations

import torch
from torch import nn

from binpick.models.unet import UNetBase

__all__ = ["RonnebergerUNet"]


def _conv(c_in: int, c_out: int, batch_norm: bool) -> list[nn.Module]:
    if not batch_norm:
        return [nn.Conv2d(c_in, c_out, 3, padding=1), nn.ReLU(inplace=True)]
    return [nn.Conv2d(c_in, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)]


def _double_conv(c_in: int, c_out: int, batch_norm: bool) -> nn.Sequential:
    return nn.Sequential(*_conv(c_in, c_out, batch_norm), *_conv(c_out, c_out, batch_norm))


class RonnebergerUNet(UNetBase):
    """U-Net (Ronneberger 2015) with 'same' padding: image → per-pixel class logits.

    Encoder: ``depth`` levels of two 3×3 convolutions + ReLU, ``base_filters``
    channels doubling per level, 2×2 max-pooling between levels. Decoder: a
    2×2 transposed convolution halving the channels, concatenation with the
    encoder map of that level, two 3×3 convolutions + ReLU. A 1×1 convolution
    gives ``n_classes`` logits (softmax in the loss and the predictor).

    Seed 002 trains the Keras U-Net with 16 base filters at 656×656 (Table 1:
    1,941,173 parameters). ``RonnebergerUNet(base_filters=16, batch_norm=False)``
    has exactly that count; binpick's default is 8 filters (486 k parameters) at
    a third of the pixels, which trains in minutes on a 2-core CPU. Batch
    normalisation is an option; with batches of 4 it made training slower.

    Args:
        in_channels: 3 for RGB.
        n_classes: classes including background (seed 002: 5).
        base_filters: channels of the first level (Keras U-Net: 16).
        depth: levels including the bottleneck (Ronneberger: 5).
        batch_norm: batch normalisation after each 3×3 convolution (folded into the
            convolution in the ONNX export).

    Shapes: input ``(B, in_channels, H, W)`` float32 in [0, 1], H and W multiples
    of ``2**(depth-1)``; output ``(B, n_classes, H, W)`` logits.
    """

    OUTPUT = "logits"

    def __init__(self, in_channels: int = 3, n_classes: int = 5, base_filters: int = 8, depth: int = 5,
                 batch_norm: bool = False) -> None:
        super().__init__()
        if depth < 2 or n_classes < 2 or base_filters < 1:
            raise ValueError(f"need depth >= 2, n_classes >= 2, base_filters >= 1; got {depth}, {n_classes}, "
                             f"{base_filters}")
        self.config = {"in_channels": int(in_channels), "n_classes": int(n_classes),
                       "base_filters": int(base_filters), "depth": int(depth), "batch_norm": bool(batch_norm)}
        widths = [base_filters * 2**k for k in range(depth)]
        self.down = nn.ModuleList(_double_conv(c_in, c_out, batch_norm)
                                  for c_in, c_out in zip([in_channels, *widths[:-1]], widths))
        self.pool = nn.MaxPool2d(2, 2)
        self.up = nn.ModuleList(nn.ConvTranspose2d(widths[k + 1], widths[k], 2, stride=2) for k in range(depth - 1))
        self.merge = nn.ModuleList(_double_conv(2 * widths[k], widths[k], batch_norm) for k in range(depth - 1))
        self.head = nn.Conv2d(widths[0], n_classes, 1)
        self._init_weights()

    def _init_weights(self) -> None:
        # Ronneberger §3: Gaussian weights with std √(2/N), N the inputs of a unit (He init). With
        # PyTorch's default init the 23 layers shrank the signal and the border classes took over a
        # thousand Adam steps to appear at all.
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def _decode(self, k: int, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.merge[k](torch.cat([self.up[k](x), skip], dim=1))
