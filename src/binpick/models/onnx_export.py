"""Export a model to ONNX for onnxruntime inference (dynamic batch axis)."""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from binpick.atomic_io import write_bytes_atomic

__all__ = ["INPUT_NAME", "ONNX_FILE", "OPSET", "OUTPUT_NAME", "export_onnx"]

ONNX_FILE = "model.onnx"
INPUT_NAME = "input"
OUTPUT_NAME = "output"
OPSET = 17

if TYPE_CHECKING:
    from torch import nn


def export_onnx(model: nn.Module, path: Path, input_shape: Sequence[int]) -> Path:
    """Write ``model`` as ONNX to ``path`` (atomically).

    Args:
        input_shape: ``(C, H, W)`` or ``(B, C, H, W)`` of the example input; the batch
            axis is exported dynamic, H and W fixed.

    Uses the TorchScript exporter (``dynamo=False``): it needs no onnxscript and
    gives a plain Conv/MaxPool/Resize graph that onnxruntime fuses well.
    """
    import torch

    shape = tuple(int(s) for s in input_shape)
    if len(shape) == 3:
        shape = (1, *shape)
    was_training = model.training
    model.eval()
    buf = io.BytesIO()
    try:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the legacy exporter's deprecation notice
            torch.onnx.export(model, (torch.zeros(shape),), buf, dynamo=False, opset_version=OPSET,
                              input_names=[INPUT_NAME], output_names=[OUTPUT_NAME],
                              dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}})
    finally:
        model.train(was_training)
    write_bytes_atomic(Path(path), buf.getvalue())
    return Path(path)
