"""Models of recipe ``unet-watershed``: labelled bin captures → a 5-class U-Net, cached by configuration."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick.collect.bin_captures import BinCaptureConfig, capture_bins
from binpick.collect.workcell import Workcell
from binpick.pipeline.cache import cached_step, part_identity
from binpick.recipes.empty_reference import onboard_empty_reference
from binpick.recipes.two_level_models import every
from binpick.training.config import TrainConfig, default_train_config

__all__ = ["UNetOnboardingConfig", "UNetModel", "onboard_unet", "unet_key"]

Say = Callable[[str], None]
SCOPE = "unet-watershed"


@dataclass(frozen=True)
class UNetOnboardingConfig:
    capture: BinCaptureConfig = field(default_factory=BinCaptureConfig)
    train: TrainConfig = field(default_factory=lambda: default_train_config("unet"))


@dataclass(frozen=True)
class UNetModel:
    """A trained U-Net folder, the captures it learnt from, and the cell's empty-bin reference."""

    root: Path
    empty_reference: Path | None = None

    @property
    def model(self) -> Path:
        return self.root / "model"

    @property
    def captures(self) -> Path:
        return self.root / "captures"

    @property
    def manifest(self) -> dict:
        return json.loads((self.captures / "manifest.json").read_text())

    @property
    def n_object_classes(self) -> int:
        return int(self.manifest["n_object_classes"])

    @property
    def class_of_part(self) -> dict[str, int]:
        return dict(self.manifest["classes_by_part"])

    @property
    def class_names(self) -> tuple[str, ...]:
        """The part class of each object class id 1..K."""
        by_id = {v: k for k, v in self.class_of_part.items()}
        return tuple(by_id[i] for i in sorted(by_id))


def unet_key(work: Workcell, parts: tuple[str, ...], cfg: UNetOnboardingConfig) -> dict:
    """What the captures and the model depend on."""
    return {"cell": work.cell.describe().identity(), "parts": [part_identity(p) for p in parts],
            "capture": dataclasses.asdict(cfg.capture), "train": cfg.train.to_dict()}


def onboard_unet(work: Workcell, cfg: UNetOnboardingConfig, parts: tuple[str, ...], say: Say = lambda _m: None,
                 root: Path | None = None, empty_reference: bool = True) -> UNetModel:
    """The U-Net of ``parts``: from the cache, or captured and trained now (resumable)."""
    names = ", ".join(Path(p).name for p in parts)

    def build(folder: Path) -> None:
        from binpick.training.trainer import train_model

        say(f"no U-Net for {names} yet: capturing {cfg.capture.n_images} labelled bins into {folder / 'captures'}")
        capture_bins(folder / "captures", work, cfg.capture, say,
                     progress=every(10, lambda i, n: say(f"  captured {i}/{n} bins")))
        say(f"training the U-Net ({cfg.train.epochs} epochs at {cfg.train.input_size[0]}×{cfg.train.input_size[1]})")
        train_model("unet", folder / "captures", folder / "model", cfg.train, progress=True)

    empty = onboard_empty_reference(work, say, root) if empty_reference else None  # first: on the fresh cell
    folder = cached_step(SCOPE, "unet", unet_key(work, parts, cfg), build, say, root,
                         verify=("model/*", "captures/manifest.json"), what=f"U-Net of {names}")
    return UNetModel(folder, empty)
