"""Model names → classes. ``build_model("locator")`` is the CFN, ``build_model("segmenter")`` the U-Net."""

from __future__ import annotations

from typing import Any

from torch import nn

from binpick.errors import UnknownNameError
from binpick.models.cfn import CFNLocator
from binpick.models.pose_cnns import NormalCNN, OcclusionCNN, PositionCNN
from binpick.models.unet import UNetSegmenter
from binpick.models.unet_ronneberger import RonnebergerUNet

__all__ = ["MODELS", "build_model", "model_name", "model_names"]

# Later models (HOG/pose CNNs, a 5-class U-Net…) register here under a new name.
MODELS: dict[str, type[nn.Module]] = {
    "locator": CFNLocator,
    "segmenter": UNetSegmenter,
    "unet": RonnebergerUNet,  # seed 002
    "normal": NormalCNN,  # seed 001
    "position": PositionCNN,
    "occlusion": OcclusionCNN,
}


def model_names() -> list[str]:
    return sorted(MODELS)


def build_model(name: str, **kwargs: Any) -> nn.Module:
    """A fresh (randomly initialised) model ``name`` built with ``kwargs``.

    Raises:
        UnknownNameError: ``name`` is not registered (the message lists the valid names).
    """
    if name not in MODELS:
        raise UnknownNameError("model", name, MODELS)
    return MODELS[name](**kwargs)


def model_name(model: nn.Module) -> str:
    """The registered name of ``model``'s class."""
    for name, cls in MODELS.items():
        if type(model) is cls:
            return name
    raise UnknownNameError("model class", type(model).__name__, [c.__name__ for c in MODELS.values()])
