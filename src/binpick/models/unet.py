"""The second-level segmenter: the small U-Net of seed 000 §3.3."""

from __future__ import annotations

import torch
from torch import nn

from binpick.models.exposure import normalize_exposure

__all__ = ["UNetBase", "UNetSegmenter"]


class UNetBase(nn.Module):
    """The U pass every U-Net here shares. Subclasses build ``down`` (one module per level), ``pool``,
    ``head`` and ``_decode(k, x, skip)``, which merges the map coming up with level ``k``'s skip."""

    config: dict

    @property
    def multiple(self) -> int:
        """H and W must be multiples of this."""
        return 2 ** (self.config["depth"] - 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for k, conv in enumerate(self.down):
            x = conv(x if k == 0 else self.pool(x))
            skips.append(x)
        x = skips.pop()
        for k in reversed(range(len(self.down) - 1)):
            x = self._decode(k, x, skips.pop())
        return self.head(x)


def _conv(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1), nn.ReLU(inplace=True))


class UNetSegmenter(UNetBase):
    """Small U-Net: image → per-pixel class logits (seed 000 §3.3, eq 15).

    Encoder: ``depth`` levels of one 3×3 'same' convolution + ReLU, starting at
    ``base_filters`` and doubling per level, with a 2×2 max-pool (stride 2)
    between levels. Decoder, per level going up: nearest 2× upsampling, a 3×3
    convolution halving the channels, concatenation with the encoder map of
    that level, and a 3×3 convolution back to that level's channels. A final
    1×1 convolution maps to ``n_classes`` logits. Softmax (eq 15) is applied
    by the loss and by :class:`binpick.models.predictor.Predictor`, not here,
    so training uses the numerically stable log-softmax.

    The paper says "eight convolutional layers" and a final 1×1 convolution
    over 16 channels, which matches a decoder without the post-concatenation
    convolution (4 + 3 + 1 layers, the top concat being 8 + 8 = 16 channels);
    its text, however, lists that convolution, and so does this class (4 + 6 + 1
    layers at depth 4), which costs little and smooths the concatenated maps.

    Args:
        in_channels: 3 for RGB.
        n_classes: output classes including background (class 0).
        base_filters: channels of the first level (paper: 8).
        depth: encoder levels (paper: 4).
        exposure_norm: scale each image to a fixed mean level first
            (:func:`binpick.models.exposure.normalize_exposure`; beyond the paper, off by default).

    Shapes: input ``(B, in_channels, H, W)`` float32 in [0, 1] with H and W
    multiples of ``2**(depth-1)``; output ``(B, n_classes, H, W)`` logits.
    """

    OUTPUT = "logits"  # the predictor applies softmax over dim 1

    def __init__(self, in_channels: int = 3, n_classes: int = 2, base_filters: int = 8, depth: int = 4,
                 exposure_norm: bool = False) -> None:
        super().__init__()
        if depth < 1 or n_classes < 2 or base_filters < 1:
            raise ValueError(f"need depth >= 1, n_classes >= 2, base_filters >= 1; got {depth}, {n_classes}, "
                             f"{base_filters}")
        self.config = {"in_channels": int(in_channels), "n_classes": int(n_classes),
                       "base_filters": int(base_filters), "depth": int(depth), "exposure_norm": bool(exposure_norm)}
        widths = [base_filters * 2**k for k in range(depth)]
        self.down = nn.ModuleList(_conv(c_in, c_out) for c_in, c_out in zip([in_channels, *widths[:-1]], widths))
        self.pool = nn.MaxPool2d(2, 2)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        # level k (0 = top): halve widths[k+1] → widths[k], concat → 2·widths[k], conv → widths[k]
        self.up_conv = nn.ModuleList(_conv(widths[k + 1], widths[k]) for k in range(depth - 1))
        self.merge = nn.ModuleList(_conv(2 * widths[k], widths[k]) for k in range(depth - 1))
        self.head = nn.Conv2d(widths[0], n_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return super().forward(normalize_exposure(x) if self.config["exposure_norm"] else x)

    def _decode(self, k: int, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.merge[k](torch.cat([self.up_conv[k](self.up(x)), skip], dim=1))
