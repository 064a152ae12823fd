"""Save and load models without pickle: ``model.safetensors`` (weights) + ``model.json`` (how to rebuild).

``model.json``::

    {"format": "binpick-model/1", "name": "segmenter", "kwargs": {...constructor kwargs...},
     "binpick_version": "0.1.0", "output": "logits", "input_shape": [3, 96, 128]}

``input_shape`` ``(C, H, W)`` is the size the model was trained at (optional).
Both files are written atomically; the weights first, so a ``model.json`` never
points at missing weights.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic
from binpick.errors import DatasetError

if TYPE_CHECKING:  # torch is imported only to save or load weights: the ONNX predictor does not need it
    import torch
    from torch import nn

__all__ = ["FORMAT", "INFO", "WEIGHTS", "load_model", "read_model_info", "save_model", "state_dict_copy"]

FORMAT = "binpick-model/1"
WEIGHTS = "model.safetensors"
INFO = "model.json"


def save_model(model: nn.Module, out_dir: Path, input_shape: Sequence[int] | None = None) -> Path:
    """Write ``out_dir/model.safetensors`` and ``out_dir/model.json``; returns ``out_dir``.

    The model class must keep its constructor kwargs in ``self.config``.
    """
    from safetensors.torch import save as st_save

    from binpick.models.registry import model_name

    out = Path(out_dir)
    tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    write_bytes_atomic(out / WEIGHTS, st_save(tensors))
    info: dict[str, Any] = {"format": FORMAT, "name": model_name(model), "kwargs": dict(model.config),
                            "binpick_version": __version__, "output": getattr(model, "OUTPUT", "raw")}
    if input_shape is not None:
        info["input_shape"] = [int(s) for s in input_shape]
    write_json_atomic(out / INFO, info)
    return out


def read_model_info(model_dir: Path) -> dict[str, Any]:
    """The parsed ``model.json`` of ``model_dir``.

    Raises:
        DatasetError: the folder has no readable ``model.json``.
    """
    path = Path(model_dir) / INFO
    if not path.is_file():
        raise DatasetError(f"{model_dir} has no {INFO}: train a model there first", step="train",
                           inputs={"out": model_dir})
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError):
        raise DatasetError(f"{path} is unreadable: train the model again") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise DatasetError(f"{path} is not a binpick model ({FORMAT}): train the model again")
    shape = info.get("input_shape")
    problems = [k for k, ok in (("name", isinstance(info.get("name"), str)),
                                ("kwargs", isinstance(info.get("kwargs"), dict)),
                                ("input_shape", shape is None or (isinstance(shape, list) and len(shape) == 3 and all(
                                    isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in shape))))
                if not ok]
    if problems:
        raise DatasetError(f"{path} has a malformed {problems[0]}: train the model again")
    return info


def load_model(model_dir: Path) -> nn.Module:
    """Rebuild the model of ``model_dir`` from ``model.json`` and load its weights (eval mode)."""
    from safetensors.torch import load as st_load

    from binpick.models.registry import build_model

    info = read_model_info(model_dir)
    weights = Path(model_dir) / WEIGHTS
    if not weights.is_file():
        raise DatasetError(f"{model_dir} has {INFO} but no {WEIGHTS}: train the model again")
    try:
        model = build_model(info["name"], **info["kwargs"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise DatasetError(f"{model_dir}/{INFO} does not describe a model binpick can build ({type(e).__name__}: "
                           f"{str(e).splitlines()[0][:120] if str(e) else ''}); train the model again") from None
    try:
        state = st_load(weights.read_bytes())
    except Exception as e:  # noqa: BLE001 — safetensors raises its own error types on a damaged file
        raise DatasetError(f"{weights} is not a readable safetensors file ({type(e).__name__}); train the model "
                           "again") from None
    try:
        model.load_state_dict(state, strict=True)
    except (RuntimeError, KeyError, ValueError) as e:
        first = str(e).strip().splitlines()
        raise DatasetError(f"{weights} does not fit the model of {INFO} ({first[0][:160] if first else ''}); the "
                           "folder mixes two models: train it again") from None
    return model.eval()


def state_dict_copy(model: nn.Module) -> dict[str, torch.Tensor]:
    """A detached CPU copy of ``model``'s state (e.g. the best weights so far)."""
    return {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
