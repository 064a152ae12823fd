"""``binpick bench models``: batch-1 latency of every registered network through onnxruntime.

Each model is built at its working input size (the default training config of
its kind), with untrained weights (latency does not depend on the values),
exported to ONNX in a temporary folder and run through
:class:`binpick.models.predictor.Predictor` with 1 and with 2 intra-op threads.
"""

from __future__ import annotations

import platform
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from binpick.bench.timing import median_ms

__all__ = ["bench_models", "working_input_shape"]


def working_input_shape(name: str) -> tuple[int, int, int]:
    """``(C, H, W)`` model ``name`` runs at in the recipes: its training kind's default ``input_size``,
    or the class attribute ``BENCH_INPUT_SHAPE`` for a model without a training kind of the same name."""
    from binpick.models.registry import MODELS
    from binpick.training.config import TRAIN_KINDS, default_train_config

    if name in TRAIN_KINDS:
        w, h = default_train_config(name).input_size
        return (3, h, w)
    return tuple(MODELS[name].BENCH_INPUT_SHAPE)


def _model_kwargs(name: str, shape: tuple[int, int, int]) -> dict[str, Any]:
    return {"input_size": shape[1]} if name == "locator" else {}




def _torch_detector_row(name: str, repeats: int) -> dict[str, Any]:
    """Batch-1 eval-mode latency of a detector (e.g. ``mask_rcnn``) through torch at its default size,
    untrained (random weights give the same work up to the number of boxes kept), 1 and 2 threads."""
    import torch

    from binpick.models.registry import build_model

    torch.manual_seed(0)
    model = build_model(name).eval()
    w, h = model.config.get("max_size", 320), model.config.get("min_size", 256)
    x = [torch.rand(3, h, w)]
    row: dict[str, Any] = {"params": int(sum(p.numel() for p in model.parameters())), "input_shape": [3, h, w],
                           "backend": "torch"}
    prev = torch.get_num_threads()
    try:
        for threads, key in ((1, "ms_1thread"), (2, "ms_2threads")):
            torch.set_num_threads(threads)
            with torch.inference_mode():
                row[key] = median_ms(lambda: model(x), repeats, 1)
    finally:
        torch.set_num_threads(prev)
    return row


def bench_models(repeats: int = 300, warmup: int = 30,
                 progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """``{name: {"ms_1thread", "ms_2threads", "params", "input_shape"}}`` plus a ``"_meta"`` entry.

    ``ms_*``: median wall time (ms) of one batch-1 ONNX Runtime call over ``repeats`` runs
    after ``warmup`` runs, including the softmax the predictor applies to segmenter logits.
    """
    import torch

    from binpick.models.onnx_export import ONNX_FILE, export_onnx
    from binpick.models.predictor import Predictor
    from binpick.models.registry import LAZY_MODELS, build_model, model_names
    from binpick.models.storage import save_model

    out: dict[str, Any] = {}
    for name in model_names():
        if progress:
            progress(name)
        if name in LAZY_MODELS:  # detectors: no ONNX export (data-dependent post-processing); torch timing
            out[name] = _torch_detector_row(name, max(repeats // 30, 5))
            continue
        shape = working_input_shape(name)
        torch.manual_seed(0)
        model = build_model(name, **_model_kwargs(name, shape)).eval()
        x = np.random.default_rng(0).random((1, *shape), dtype=np.float32)
        row: dict[str, Any] = {"params": int(sum(p.numel() for p in model.parameters())), "input_shape": list(shape)}
        with tempfile.TemporaryDirectory(prefix="binpick-bench-") as tmp:
            save_model(model, Path(tmp), shape)
            export_onnx(model, Path(tmp) / ONNX_FILE, shape)
            for threads, key in ((1, "ms_1thread"), (2, "ms_2threads")):
                pred = Predictor.load(Path(tmp), threads=threads, backend="onnx")
                row[key] = median_ms(lambda p=pred, x=x: p(x), repeats, warmup)
        out[name] = row
    out["_meta"] = {"repeats": repeats, "warmup": warmup, "batch": 1, "backend": "onnxruntime",
                    "onnxruntime": _ort_version(), "machine": platform.processor() or platform.machine(),
                    "python": platform.python_version()}
    return out


def _ort_version() -> str:
    import onnxruntime

    return str(onnxruntime.__version__)
