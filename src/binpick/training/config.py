"""Typed, frozen configuration of one training run, saved as ``train_config.json`` beside the model."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from binpick.errors import ConfigError, UnknownNameError

__all__ = ["TRAIN_KINDS", "TrainConfig", "default_train_config"]

TRAIN_KINDS = ("locator", "segmenter", "unet", "normal", "position", "occlusion", "grasp")


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters of a training run (shared by every model kind).

    Attributes:
        epochs: maximum passes over the training split.
        batch_size: images per optimiser step.
        lr: Adam learning rate at the start of the schedule.
        weight_decay: Adam L2 weight decay.
        val_fraction: share of the samples held out for validation (split by ``seed``).
        patience: stop when the validation metric has not improved for this many
            epochs; 0 disables early stopping.
        schedule: ``"cosine"`` (cosine decay to ``lr · min_lr_ratio`` over ``epochs``),
            ``"plateau"`` (halve when the validation metric stalls for ``patience // 3 + 1``
            epochs) or ``"constant"``.
        min_lr_ratio: floor of the cosine schedule, fraction of ``lr``.
        input_size: network input ``(width, height)`` in pixels; images (and masks,
            nearest) are resized to it once, when the dataset is loaded.
        augment: random horizontal/vertical flips of training batches (labels follow), and the
            colour augmentation of kinds that have one (``unet``).
        channel_shuffle: share of training images whose colour channels are shuffled (kinds with
            colour augmentation).
        contrast: range of the random contrast factor (kinds with colour augmentation).
        exposure_share: share of training images re-exposed (kinds with exposure augmentation:
            ``locator``, ``segmenter``): scaled so that their mean level is drawn from
            ``exposure_mean``, then quantised to 8 bits, as a camera sees a darker or brighter scene.
        exposure_mean: range of the re-exposed images' mean level in [0, 1].
        exposure_norm: the network scales each image to a fixed mean level first (``locator``,
            ``segmenter``: a constructor kwarg, saved in ``model.json``).
        class_weights: per-class cross-entropy weights of class-map kinds (``unet``): ``"none"``,
            ``"inverse_sqrt"`` (∝ 1/√pixel share) or ``"inverse"`` (∝ 1/share), see
            :func:`binpick.training.class_weights.class_weights`; for ``grasp`` the same rules weigh
            successful against failed attempts (the positive weighting for datasets where successes are rare).
        seed: split, initialisation and batch order derive from it.
        threads: torch CPU threads.
        max_samples: use only the first N samples of the dataset (None = all).
    """

    epochs: int = 20
    batch_size: int = 32
    lr: float = 3e-3
    weight_decay: float = 0.0
    val_fraction: float = 0.1
    patience: int = 0
    schedule: Literal["cosine", "plateau", "constant"] = "cosine"
    min_lr_ratio: float = 0.02
    input_size: tuple[int, int] = (256, 256)
    augment: bool = True
    channel_shuffle: float = 0.5
    contrast: tuple[float, float] = (0.6, 1.4)
    exposure_share: float = 0.0
    exposure_mean: tuple[float, float] = (0.03, 0.3)
    exposure_norm: bool = False
    class_weights: Literal["none", "inverse_sqrt", "inverse"] = "none"
    seed: int = 0
    threads: int = 2
    max_samples: int | None = None

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
        if not (isinstance(self.patience, int) and self.patience >= 0):
            raise ConfigError(f"patience must be an integer >= 0 (0 = no early stopping), got {self.patience!r}")
        if not float(self.lr) > 0:
            raise ConfigError(f"lr must be > 0, got {self.lr!r}")
        if float(self.weight_decay) < 0:
            raise ConfigError(f"weight_decay must be >= 0, got {self.weight_decay!r}")
        if not 0.0 < float(self.val_fraction) < 1.0:
            raise ConfigError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")
        if not 0.0 <= float(self.min_lr_ratio) <= 1.0:
            raise ConfigError(f"min_lr_ratio must be in [0, 1], got {self.min_lr_ratio!r}")
        if self.schedule not in ("cosine", "plateau", "constant"):
            raise UnknownNameError("schedule", str(self.schedule), ("cosine", "plateau", "constant"))
        if len(self.input_size) != 2 or min(int(s) for s in self.input_size) < 8:
            raise ConfigError(f"input_size must be (width, height) of at least 8 px, got {self.input_size!r}")
        object.__setattr__(self, "input_size", (int(self.input_size[0]), int(self.input_size[1])))
        if self.class_weights not in ("none", "inverse_sqrt", "inverse"):
            raise UnknownNameError("class weighting", str(self.class_weights), ("none", "inverse_sqrt", "inverse"))
        if not 0.0 <= float(self.channel_shuffle) <= 1.0:
            raise ConfigError(f"channel_shuffle must be a share in [0, 1], got {self.channel_shuffle!r}")
        if len(self.contrast) != 2 or not 0.0 < float(self.contrast[0]) <= float(self.contrast[1]):
            raise ConfigError(f"contrast must be (low, high) with 0 < low <= high, got {self.contrast!r}")
        object.__setattr__(self, "contrast", (float(self.contrast[0]), float(self.contrast[1])))
        if not 0.0 <= float(self.exposure_share) <= 1.0:
            raise ConfigError(f"exposure_share must be a share in [0, 1], got {self.exposure_share!r}")
        lo_hi = tuple(float(v) for v in self.exposure_mean)
        if len(lo_hi) != 2 or not 0.0 < lo_hi[0] <= lo_hi[1] <= 1.0:
            raise ConfigError(f"exposure_mean must be (low, high) with 0 < low <= high <= 1, "
                              f"got {self.exposure_mean!r}")
        object.__setattr__(self, "exposure_mean", (float(self.exposure_mean[0]), float(self.exposure_mean[1])))
        if self.max_samples is not None and int(self.max_samples) < 2:
            raise ConfigError(f"max_samples must be >= 2 (a training and a validation sample) or None, "
                              f"got {self.max_samples!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (tuples become lists)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; unknown keys are a :class:`ConfigError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown training config keys {unknown}; valid keys: {', '.join(sorted(names))}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


# Chosen on the 2-core CPU so each default run takes about 1–2 minutes (see README / the measured
# numbers in the training report): the locator sees series 1 at the paper's 256×256, the segmenter
# the 640×480 wrist series 2 at 96×72 (a multiple of 8 for the 4-level U-Net).
_DEFAULTS: dict[str, dict[str, Any]] = {
    "locator": {"epochs": 25, "batch_size": 32, "lr": 3e-3, "input_size": (256, 256), "patience": 0,
                "exposure_share": 0.4, "exposure_norm": True},
    "segmenter": {"epochs": 40, "batch_size": 16, "lr": 5e-3, "input_size": (96, 72), "patience": 0,
                  "exposure_share": 0.4, "exposure_norm": True},
    # seed 002 §4.1: Adam 1e-3, batch 4, best by validation mean IoU; the 576×448 bin crop at 2/3 size
    # (288×224 trains in half the time, with 0.84 instead of 0.85 held-out mean IoU)
    "unet": {"epochs": 120, "batch_size": 4, "lr": 1e-3, "input_size": (384, 304), "patience": 0,
             "val_fraction": 0.05, "class_weights": "inverse_sqrt"},
    # seed 001 §4.2–4.3: Adam 1e-3 (the occlusion CNN: 1e-4 over 2 M iterations in the thesis; 1e-3 here, where
    # a run is a few thousand steps), MSE / cross-entropy, 64×64 (32×32) patches; 8-fold (4-fold) augmentation
    "normal": {"epochs": 60, "batch_size": 32, "lr": 1e-3, "input_size": (64, 64), "patience": 0},
    "position": {"epochs": 60, "batch_size": 32, "lr": 1e-3, "input_size": (64, 64), "patience": 0},
    "occlusion": {"epochs": 40, "batch_size": 32, "lr": 1e-3, "input_size": (32, 32), "patience": 0},
    # seed 003 §III-B: the grasp-angle network at binpick's scaled size (GraspAngleNet: 96×96 patches);
    # 8-fold augmentation with the tried bin turned to match, best by the validation AUC
    "grasp": {"epochs": 40, "batch_size": 64, "lr": 1e-3, "input_size": (96, 96), "patience": 0},
}


def default_train_config(kind: str, **overrides: Any) -> TrainConfig:
    """The default :class:`TrainConfig` of ``kind`` (one of :data:`TRAIN_KINDS`), with ``overrides``."""
    if kind not in _DEFAULTS:
        raise UnknownNameError("model kind", kind, _DEFAULTS)
    return TrainConfig(**{**_DEFAULTS[kind], **overrides})
