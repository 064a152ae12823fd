"""Inference: a trained model folder → numpy in, numpy out, through onnxruntime (torch as fallback).

The preprocessing helpers here are the ones the training data loader uses, so
an image is resized and scaled exactly the same way at training and at run time.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np

from binpick.errors import ConfigError, ImageError
from binpick.models.onnx_export import INPUT_NAME, ONNX_FILE
from binpick.models.storage import read_model_info

__all__ = ["Predictor", "resize_image", "resize_mask", "softmax", "to_input"]

log = logging.getLogger(__name__)


def resize_image(rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``(H, W, 3)`` uint8 → ``(h, w, 3)`` uint8 at ``size = (w, h)``; INTER_AREA when shrinking."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ImageError(f"expected an (H, W, 3) RGB image, got shape {rgb.shape}")
    if (rgb.shape[1], rgb.shape[0]) == tuple(size):
        return rgb
    shrink = size[0] <= rgb.shape[1] and size[1] <= rgb.shape[0]
    return cv2.resize(rgb, tuple(size), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def resize_mask(mask: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` class ids → ``(h, w)`` at ``size = (w, h)``, nearest neighbour (ids stay ids)."""
    if (mask.shape[1], mask.shape[0]) == tuple(size):
        return mask
    return cv2.resize(mask, tuple(size), interpolation=cv2.INTER_NEAREST)


def to_input(images: np.ndarray | Sequence[np.ndarray], size: tuple[int, int] | None = None) -> np.ndarray:
    """RGB uint8 image(s) ``(H, W, 3)`` or ``(B, H, W, 3)`` → float32 ``(B, 3, h, w)`` in [0, 1].

    ``size = (w, h)`` resizes first (None keeps the size). Seed 000 §3.2: inputs are
    scaled from uint8 0–255 to float32 0–1.
    """
    batch = [images] if isinstance(images, np.ndarray) and images.ndim == 3 else list(images)
    if size is not None:
        batch = [resize_image(im, size) for im in batch]
    x = np.stack(batch).astype(np.float32) * np.float32(1 / 255)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


def softmax(logits: np.ndarray, axis: int = 1) -> np.ndarray:
    """Eq (15), numerically stable."""
    z = logits - logits.max(axis=axis, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


@dataclass
class Predictor:
    """A loaded model. ``predictor(x)`` with ``x`` float32 ``(B, C, H, W)`` in [0, 1] returns:

    * locator (``output == "unit_point"``): ``(B, 2)`` ``(m, n)`` in [0, 1];
    * segmenter (``output == "logits"``): ``(B, C, H, W)`` class probabilities (softmax over C).

    ``input_shape`` is ``(C, H, W)`` the model was trained at (None if unknown);
    ``input_size`` the matching ``(w, h)`` for :func:`to_input`.
    """

    info: dict[str, Any]
    backend: Literal["onnx", "torch"]
    threads: int
    _run: Any = field(repr=False)

    @classmethod
    def load(cls, model_dir: Path, threads: int = 1, backend: Literal["onnx", "torch"] = "onnx") -> Predictor:
        """Load ``model_dir`` (``model.json`` + ``model.onnx`` or ``model.safetensors``).

        ``backend="onnx"`` uses onnxruntime with ``threads`` intra-op threads; it falls
        back to torch (with a warning) when onnxruntime or ``model.onnx`` is missing.
        """
        if backend not in ("onnx", "torch"):
            raise ConfigError(f"unknown backend {backend!r}; valid backends: onnx, torch")
        if threads < 1:
            raise ConfigError(f"threads must be >= 1, got {threads}")
        model_dir = Path(model_dir)
        info = read_model_info(model_dir)
        if backend == "onnx":
            run = _onnx_runner(model_dir / ONNX_FILE, threads)
            if run is not None:
                return cls(info, "onnx", threads, run)
        return cls(info, "torch", threads, _torch_runner(model_dir, threads))

    @property
    def name(self) -> str:
        return str(self.info["name"])

    @property
    def input_shape(self) -> tuple[int, int, int] | None:
        s = self.info.get("input_shape")
        return None if s is None else (int(s[0]), int(s[1]), int(s[2]))

    @property
    def input_size(self) -> tuple[int, int] | None:
        s = self.input_shape
        return None if s is None else (s[2], s[1])

    def prepare(self, images: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """RGB uint8 image(s) → the float32 NCHW batch this model expects (resized to ``input_size``)."""
        return to_input(images, self.input_size)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if x.ndim != 4:
            raise ImageError(f"expected a float32 (B, C, H, W) batch, got shape {x.shape}")
        out = self._run(np.ascontiguousarray(x, dtype=np.float32))
        return softmax(out, axis=1) if self.info.get("output") == "logits" else out


def _onnx_runner(path: Path, threads: int):
    try:
        import onnxruntime as ort
    except ImportError:
        log.warning("onnxruntime is not installed: running %s with torch", path.parent)
        return None
    if not path.is_file():
        log.warning("%s is missing: running the model with torch", path)
        return None
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    opts.add_session_config_entry("session.set_denormal_as_zero", "1")  # subnormals are ~10× slower on CPU
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    return lambda x: sess.run(None, {INPUT_NAME: x})[0]


def _torch_runner(model_dir: Path, threads: int):
    import torch

    from binpick.models.storage import load_model

    model = load_model(model_dir)

    def run(x: np.ndarray) -> np.ndarray:
        prev = torch.get_num_threads()
        torch.set_num_threads(threads)
        try:
            with torch.inference_mode():
                return model(torch.from_numpy(x)).numpy()
        finally:
            torch.set_num_threads(prev)

    return run
