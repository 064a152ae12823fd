"""Models of recipe ``unet-watershed``: labelled bin captures → a 5-class U-Net, cached by configuration."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick import __version__
from binpick.atomic_io import write_json_atomic
from binpick.cell.sim.config import SimCellConfig
from binpick.recipes.onboarding import cache_root, every, part_identity
from binpick.synth.bin_captures import BinCaptureConfig, capture_bins
from binpick.training.config import TrainConfig, default_train_config

__all__ = ["UNetOnboardingConfig", "UNetModel", "onboard_unet", "unet_key"]

Say = Callable[[str], None]


@dataclass(frozen=True)
class UNetOnboardingConfig:
    capture: BinCaptureConfig = field(default_factory=BinCaptureConfig)
    train: TrainConfig = field(default_factory=lambda: default_train_config("unet"))


@dataclass(frozen=True)
class UNetModel:
    """A trained U-Net folder and the captures it learnt from."""

    model: Path
    captures: Path

    @property
    def root(self) -> Path:
        return self.model.parent

    @property
    def manifest(self) -> dict:
        return json.loads((self.captures / "manifest.json").read_text())

    @property
    def n_object_classes(self) -> int:
        return int(self.manifest["n_object_classes"])

    @property
    def class_of_part(self) -> dict[str, int]:
        return dict(self.manifest["classes_by_part"])


def unet_key(cell_cfg: SimCellConfig, cfg: UNetOnboardingConfig) -> str:
    """Hex digest of what the captures and the model depend on."""
    cell = cell_cfg.to_dict()
    record = {"version": __version__, "parts": [part_identity(p) for p in cell_cfg.parts],
              "cameras": cell["cameras"], "bin": cell["bin"], "capture": dataclasses.asdict(cfg.capture),
              "train": cfg.train.to_dict()}
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def onboard_unet(cell_cfg: SimCellConfig, cfg: UNetOnboardingConfig, say: Say = lambda _m: None,
                 root: Path | None = None) -> UNetModel:
    """The U-Net of ``cell_cfg.parts``: from the cache, or captured and trained now (resumable)."""
    from binpick.training.trainer import train_model

    base = Path(root or cache_root()) / "unet-watershed" / unet_key(cell_cfg, cfg)
    out = UNetModel(base / "model", base / "captures")
    names = ", ".join(Path(p).name for p in cell_cfg.parts)
    if (base / "done.json").is_file():
        say(f"U-Net for {names} found in the cache ({base})")
        return out
    say(f"no U-Net for {names} yet: capturing {cfg.capture.n_images} labelled bins into {out.captures}")
    capture_bins(out.captures, dataclasses.replace(cell_cfg, faults=type(cell_cfg.faults)()), cfg.capture, say,
                 progress=every(10, lambda i, n: say(f"  captured {i}/{n} bins")))
    say(f"training the U-Net ({cfg.train.epochs} epochs at {cfg.train.input_size[0]}×{cfg.train.input_size[1]})")
    metrics = train_model("unet", out.captures, out.model, cfg.train, progress=True)
    write_json_atomic(base / "done.json", {"parts": list(cell_cfg.parts), "onboarding": dataclasses.asdict(cfg),
                                           "metrics": metrics})
    return out

