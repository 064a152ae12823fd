"""Model names → classes. ``build_model("locator")`` is the CFN, ``build_model("segmenter")`` the U-Net."""

from __future__ import annotations

import importlib
from typing import Any

from torch import nn

from binpick.errors import UnknownNameError
from binpick.models.cfn import CFNLocator
from binpick.models.grasp_net import GraspAngleNet
from binpick.models.pose_cnns import NormalCNN, OcclusionCNN, PositionCNN
from binpick.models.unet import UNetSegmenter
from binpick.models.unet_ronneberger import RonnebergerUNet

__all__ = ["LAZY_MODELS", "MODELS", "build_model", "model_name", "model_names"]

# Later models (HOG/pose CNNs, a 5-class U-Net…) register here under a new name.
MODELS: dict[str, type[nn.Module]] = {
    "locator": CFNLocator,
    "segmenter": UNetSegmenter,
    "unet": RonnebergerUNet,  # seed 002
    "normal": NormalCNN,  # seed 001
    "position": PositionCNN,
    "occlusion": OcclusionCNN,
    "grasp": GraspAngleNet,  # seed 003
}

# "module:class" of models whose module is slow to import (torchvision adds about a second to every
# process that builds any model): imported on first use, then kept in MODELS.
LAZY_MODELS: dict[str, str] = {
    "mask_rcnn": "binpick.models.mask_rcnn:MaskRCNNSegmenter",  # seed 003 §III-A
}


def model_names() -> list[str]:
    return sorted({*MODELS, *LAZY_MODELS})


def _model_class(name: str) -> type[nn.Module]:
    if name not in MODELS:
        module, cls = LAZY_MODELS[name].split(":")
        MODELS[name] = getattr(importlib.import_module(module), cls)
    return MODELS[name]


def build_model(name: str, **kwargs: Any) -> nn.Module:
    """A fresh (randomly initialised) model ``name`` built with ``kwargs``.

    Raises:
        UnknownNameError: ``name`` is not registered (the message lists the valid names).
    """
    if name not in MODELS and name not in LAZY_MODELS:
        raise UnknownNameError("model", name, model_names())
    return _model_class(name)(**kwargs)


def model_name(model: nn.Module) -> str:
    """The registered name of ``model``'s class."""
    for name, cls in MODELS.items():
        if type(model) is cls:
            return name
    where = f"{type(model).__module__}:{type(model).__qualname__}"
    for name, path in LAZY_MODELS.items():
        if path == where:
            return name
    raise UnknownNameError("model class", type(model).__name__, [c.__name__ for c in MODELS.values()])
