"""Recipe ``unet-watershed`` (seed 002): a 5-class U-Net on the overhead image, watershed instances,
pick points from depth, suction (straight down as the paper, or along the depth's surface normal),
parts sorted by class into the tray.

As stages: overhead capture → :class:`~binpick.stages.watershed.WatershedTargets` (sense) →
:class:`~binpick.stages.suction.SuctionPick` (execute, into the class's tray slot; after a failed pick
the arm leaves the camera's view). Candidates come highest first; a point that just failed is tried
after the others.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from binpick.cell.interface import Cell
from binpick.errors import ConfigError
from binpick.control.suction_pick import SuctionPickConfig
from binpick.models.predictor import Predictor
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.networks import Classify, unet_classes
from binpick.perception.pick_points import PickPointConfig
from binpick.perception.watershed_instances import WatershedConfig
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check
from binpick.recipes.unet_models import UNetModel, UNetOnboardingConfig
from binpick.stages.looks import CameraLook, LookThenPerceive
from binpick.stages.suction import SuctionPick
from binpick.stages.watershed import WatershedTargets

__all__ = ["UNetWatershedConfig", "watershed_sense", "build_pipeline", "file_perception"]


@dataclass(frozen=True)
class UNetWatershedConfig:
    onboarding: UNetOnboardingConfig = field(default_factory=UNetOnboardingConfig)
    watershed: WatershedConfig = field(default_factory=WatershedConfig)
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.01))
    # "down": the paper's 2D planar grasp, tool straight down; "normal": along the surface normal the
    # depth gives around the pick point (a part leaning on another seals only this way).
    approach: Literal["down", "normal"] = "normal"
    max_tilt_deg: float = 50.0  # a steeper normal is not trusted (an edge, a wall): straight down instead
    points: PickPointConfig = field(default_factory=PickPointConfig)
    threads: int = 1  # inference threads
    sort_spacing_m: float = 0.15  # class k is placed this far from class k ± 1 along the tray's x axis
    # A point that failed is tried after the others (within 2 cm) while the last four failures are remembered.
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=3, avoid=AvoidConfig(radius_m=0.02, cycles=4, policy="last", max_spots=4)))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)


def watershed_sense(cell: Cell, model: UNetModel, cfg: UNetWatershedConfig,
                    classify: Classify | None = None) -> LookThenPerceive:
    """The recipe's sense stage: the overhead RGB-D frame (arm home), U-Net, watershed, pick points.
    ``classify`` replaces the U-Net (tests drive the rest with the true class map)."""
    classify = classify or unet_classes(Predictor.load(model.model, threads=cfg.threads))
    perceive = WatershedTargets(classify, model.class_names, cell.describe().bin, cfg.watershed, cfg.points,
                                cfg.approach, cfg.max_tilt_deg)
    return LookThenPerceive(CameraLook(("overhead",), home=False), perceive)


def build_pipeline(cell: Cell, model: UNetModel, cfg: UNetWatershedConfig,
                   classify: Classify | None = None) -> Pipeline:
    pick = SuctionPick(cfg.pick, sort_classes=model.class_names, sort_spacing_m=cfg.sort_spacing_m,
                       after_failure="home")
    return Pipeline("unet-watershed", watershed_sense(cell, model, cfg, classify), pick, (),
                    empty_check(cell, model.empty_reference, cfg.empty), cfg.loop)


def file_perception(model_dir: Path | None, cfg: UNetWatershedConfig) -> WatershedTargets:
    """The perceive stage on image files (the whole image): ``model_dir`` is an onboarded U-Net (the
    cache's ``unet-watershed/unet-*`` folder, with ``model/`` and ``captures/``)."""
    if model_dir is None or not (Path(model_dir) / "model").is_dir():
        raise ConfigError(f"recipe unet-watershed on files needs the folder of an onboarded U-Net (the "
                          f"cache's unet-watershed/unet-<key>, holding model/ and captures/); got {model_dir}")
    model = UNetModel(Path(model_dir))
    classify = unet_classes(Predictor.load(model.model, threads=cfg.threads))
    return WatershedTargets(classify, model.class_names, None, cfg.watershed, cfg.points, cfg.approach,
                            cfg.max_tilt_deg)
