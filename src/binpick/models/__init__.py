"""The networks of the vision recipes, their storage, ONNX export and inference.

* ``locator``: the CFN of seed 000 §3.2 (image → paste point (m, n)).
* ``segmenter``: the small U-Net of seed 000 §3.3 (image → class logits).
* ``mask_rcnn``: torchvision's Mask R-CNN on a from-scratch FPN backbone, seed 003 §III-A
  (image → instances; torch only, no ONNX). torchvision is imported through
  ``import_torchvision`` (:mod:`binpick.models.torchvision_ops`), never directly.

``build_model(name, **kwargs)``, ``save_model`` / ``load_model`` (safetensors +
JSON, no pickle), ``export_onnx``, ``Predictor.load(model_dir)`` (onnxruntime).
Names are imported lazily: ``from binpick.models import Predictor`` does not
import torch (only the torch backend and training do).
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "CFNLocator": "cfn", "cfn_param_count": "cfn", "UNetSegmenter": "unet",
    "alpha_from_areas": "losses", "balanced_cross_entropy": "losses", "mse_loss": "losses",
    "export_onnx": "onnx_export", "Predictor": "predictor", "to_input": "predictor",
    "MODELS": "registry", "build_model": "registry", "model_name": "registry", "model_names": "registry",
    "load_model": "storage", "read_model_info": "storage", "save_model": "storage",
    "MaskRCNNSegmenter": "mask_rcnn", "build_mask_rcnn": "mask_rcnn", "import_torchvision": "torchvision_ops",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'binpick.models' has no attribute {name!r}")
    return getattr(importlib.import_module(f"binpick.models.{_WHERE[name]}"), name)
