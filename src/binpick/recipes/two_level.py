"""Recipe ``two-level`` (seed 000): CFN on the overhead image, U-Net on the wrist pair, stereo servo.

As stages: :class:`~binpick.stages.overhead_fix.FirstLevel` (sense) →
:class:`~binpick.stages.stereo_servo.StereoServo` (refine) →
:class:`~binpick.stages.suction.SuctionPick` (execute); the loop keeps failed spots
(masked out of the overhead image, skipped by the stereo pair) for four cycles and
looks again up to four times per cycle when the pair sees no part.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2

from binpick.calibration.storage import load_intrinsics
from binpick.cell.interface import Cell
from binpick.control.two_level import TwoLevelConfig
from binpick.errors import ConfigError
from binpick.models.predictor import Predictor
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.networks import cfn_locator, unet_segmenter
from binpick.perception.part_look import PartLook, chromaticity, shape_references
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check
from binpick.recipes.two_level_models import ModelSet, OnboardingConfig
from binpick.stages.overhead_fix import FirstLevel
from binpick.stages.stereo_servo import StereoServo
from binpick.stages.suction import SuctionPick
from binpick.synth.photo_folder import (
    load_photo_folder,
    part_mask,
    part_pixels,
    part_silhouette_areas_m2,
)

__all__ = ["TwoLevelRecipeConfig", "TwoLevelStages", "build_stages", "build_pipeline", "operating_threshold",
           "part_look", "part_height"]


@dataclass(frozen=True)
class TwoLevelRecipeConfig:
    controller: TwoLevelConfig = field(default_factory=TwoLevelConfig)
    onboarding: OnboardingConfig = field(default_factory=OnboardingConfig)
    threads: int = 1  # inference threads per network
    # Failed spots masked for 4 cycles (3.5 cm); when the pair sees no part, up to 4 more looks per cycle.
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=4, looks_per_cycle=5,
        avoid=AvoidConfig(radius_m=0.035, cycles=4, policy="keep")))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)


@dataclass(frozen=True, eq=False)
class TwoLevelStages:
    """The recipe's stages on its onboarded models (a bench drives them one by one)."""

    first_level: FirstLevel
    stereo: StereoServo
    pick: SuctionPick


def build_stages(cell: Cell, models: ModelSet, cfg: TwoLevelRecipeConfig) -> TwoLevelStages:
    """The stages on ONNX Runtime sessions of the two trained networks; the working plane from the photos."""
    locate = cfn_locator(Predictor.load(models.locator, threads=cfg.threads))
    segment = unet_segmenter(Predictor.load(models.segmenter, threads=cfg.threads),
                             operating_threshold(models.segmenter))
    bg = cv2.imread(str(models.overhead_background), cv2.IMREAD_COLOR)
    ctl = cfg.controller
    if ctl.plane_z_m is None or ctl.min_part_z_m is None:
        floor_z, height = part_height(models.photos)
        ctl = dataclasses.replace(
            ctl, plane_z_m=floor_z + height if ctl.plane_z_m is None else ctl.plane_z_m,
            min_part_z_m=floor_z + height / 2 if ctl.min_part_z_m is None else ctl.min_part_z_m)
    look = part_look(models)
    bin_box = next((box for name, box in cell.workspace.low_zones if name == "bin"), None)
    return TwoLevelStages(FirstLevel(locate, segment, ctl, bin_box, None if bg is None else bg[..., ::-1].copy(), look),
                          StereoServo(segment, ctl, look), SuctionPick(ctl.pick))


def build_pipeline(cell: Cell, models: ModelSet, cfg: TwoLevelRecipeConfig) -> Pipeline:
    s = build_stages(cell, models, cfg)
    return Pipeline("two-level", s.first_level, s.pick, (s.stereo,), empty_check(cell, models.empty_reference,
                                                                                  cfg.empty), cfg.loop)


def part_height(photos: Path) -> tuple[float, float]:
    """``(bin floor z, tallest part's height lying flat)`` in metres, from the photo session's ``manifest.json``."""
    manifest = photos / "manifest.json"
    try:
        m = json.loads(manifest.read_text())
        return float(m["bin_floor_z_m"]), max(float(h) for h in m["part_height_m"].values())
    except (OSError, KeyError, TypeError, ValueError):
        raise ConfigError(f"{manifest} gives no bin_floor_z_m and part_height_m (the part's height above the "
                          "floor, lying flat, metres): add them, or set the working plane "
                          "(controller.plane_z_m, metres above the robot base)") from None


def part_look(models: ModelSet) -> PartLook:
    """The parts' silhouette areas (m², the wrist photos the segmenter was trained from), each part type's
    colour and the shapes (the overhead photos): what both levels accept as a part."""
    return _part_look(models.photos, models.wrist_calibration, models.overhead_calibration)


@functools.lru_cache(maxsize=8)
def _part_look(photos: Path, wrist_calibration: Path, overhead_calibration: Path) -> PartLook:
    # Reading and cutting out the photo folder takes about a second; a bench builds the stages per bin.
    # A finished photo session is never rewritten (another configuration is another folder).
    wrist = load_photo_folder(photos, 2, load_intrinsics(wrist_calibration))
    overhead = load_photo_folder(photos, 1, load_intrinsics(overhead_calibration))
    masks = [part_mask(spec) for spec in overhead.parts]
    chromas = tuple(chromaticity(part_pixels(dataclasses.replace(overhead, parts=tuple(s for s in overhead.parts
                                                                              if s.class_id == k))))
                    for k in sorted({s.class_id for s in overhead.parts}))
    return PartLook(part_silhouette_areas_m2(wrist), chromas, shape_references(masks))


def operating_threshold(model_dir: Path) -> float | None:
    """The segmenter's cut on its raw output: chosen on validation (``metrics.json``), else the balanced
    loss's α it was trained with (``train_config.json``), else None."""
    for name, keys in (("metrics.json", ("best", "val_threshold")), ("train_config.json", ("extras", "alpha"))):
        try:
            value = json.loads((model_dir / name).read_text())
            for k in keys:
                value = value[k]
            return float(value)
        except (OSError, KeyError, TypeError, ValueError):
            continue
    return None
