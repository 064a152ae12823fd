"""Recipe ``watershed-stereo``, put together from existing stages: seed 002's watershed instances on the
overhead RGB-D image, each refined by seed 000's wrist stereo look before the suction pick.

The overhead depth camera finds and orders the parts (U-Net classes, watershed instances, pick points
from depth); the wrist pair then servoes over each candidate and picks at the pair's own estimate of the
top face, which a coarse overhead depth can miss by millimetres. Onboarding is both seeds' own: the
U-Net from labelled bin captures, the wrist segmenter from the photo session.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from binpick.cell.interface import Cell
from binpick.collect.workcell import Workcell
from binpick.pipeline.pipeline import Pipeline
from binpick.recipes.empty_reference import empty_check
from binpick.recipes.two_level import TwoLevelRecipeConfig, build_stages
from binpick.recipes.two_level_models import ModelSet
from binpick.recipes.two_level_models import onboard as onboard_two_level
from binpick.recipes.unet_models import UNetModel, onboard_unet
from binpick.recipes.unet_watershed import UNetWatershedConfig, watershed_sense

__all__ = ["WatershedStereoConfig", "WatershedStereoModels", "onboard", "build_pipeline"]


@dataclass(frozen=True)
class WatershedStereoConfig:
    """The two seeds' own settings; the loop is seed 002's (failed points tried last)."""

    watershed: UNetWatershedConfig = field(default_factory=UNetWatershedConfig)
    stereo: TwoLevelRecipeConfig = field(default_factory=TwoLevelRecipeConfig)

    @property
    def points(self):
        return self.watershed.points


@dataclass(frozen=True)
class WatershedStereoModels:
    unet: UNetModel
    two_level: ModelSet

    @property
    def root(self):
        return self.unet.root

    @property
    def class_of_part(self) -> dict[str, int]:
        return self.unet.class_of_part


def onboard(work: Workcell, cfg: WatershedStereoConfig, parts: tuple[str, ...], say) -> WatershedStereoModels:
    return WatershedStereoModels(onboard_unet(work, cfg.watershed.onboarding, parts, say),
                                 onboard_two_level(work, cfg.stereo.onboarding, parts, say))


def build_pipeline(cell: Cell, models: WatershedStereoModels, cfg: WatershedStereoConfig) -> Pipeline:
    stereo = build_stages(cell, models.two_level, cfg.stereo)
    pick = dataclasses.replace(stereo.pick, after_failure="home")
    return Pipeline("watershed-stereo", watershed_sense(cell, models.unet, cfg.watershed), pick, (stereo.stereo,),
                    empty_check(cell, models.unet.empty_reference, cfg.watershed.empty), cfg.watershed.loop)
