"""Recipe ``binpick``: suction with no training, for any part.

As stages: overhead RGB-D capture (arm home) → :class:`~binpick.stages.depth_suction.DepthSuction`
(class-agnostic depth segments, the empty bin's depth as the support, seal-scored sites; uncovered, then
highest, then best sealed first) → :class:`~binpick.stages.suction.SuctionPick` (along the site's normal,
into the tray; after a failed pick the arm leaves the camera's view). Onboarding is the cell's empty-bin
reference only: nothing is learnt, so a new part is picked at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick.cell.interface import Cell
from binpick.collect.empty_reference import load_empty_reference
from binpick.collect.workcell import Workcell
from binpick.control.suction_pick import SuctionPickConfig
from binpick.perception.depth_segments import DepthSegmentConfig
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.suction_seal import SealConfig
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check, onboard_empty_reference
from binpick.stages.depth_suction import DepthSuction
from binpick.stages.looks import CameraLook, LookThenPerceive
from binpick.stages.suction import SuctionPick

__all__ = ["BinpickConfig", "BinpickModels", "onboard", "depth_suction_stage", "build_pipeline"]


@dataclass(frozen=True)
class BinpickConfig:
    segments: DepthSegmentConfig = field(default_factory=DepthSegmentConfig)
    seal: SealConfig = field(default_factory=SealConfig)  # cup_radius_m follows the cell's tool
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.01))
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=3, avoid=AvoidConfig(radius_m=0.02, cycles=4, policy="last", max_spots=4)))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)


@dataclass(frozen=True)
class BinpickModels:
    """What onboarding made: the empty-bin reference folder (None for a cell without a fixed depth camera)."""

    empty_reference: Path | None

    @property
    def root(self) -> Path | None:
        return self.empty_reference


def onboard(work: Workcell, cfg: BinpickConfig, parts: tuple[str, ...],
            say: Callable[[str], None] = lambda _m: None) -> BinpickModels:
    """Zero training: only the empty bin's reference depth (cached per cell)."""
    return BinpickModels(onboard_empty_reference(work, say))


def depth_suction_stage(cell: Cell | None, models: BinpickModels | None, cfg: BinpickConfig) -> DepthSuction:
    """The perceive stage for ``cell`` (None: image files, the whole image, no support reference)."""
    seal = cfg.seal
    if cell is not None:
        radius = cell.describe().tool.params.get("cup_radius_m")
        seal = dataclasses.replace(seal, cup_radius_m=float(radius)) if radius else seal
    empty = None
    if models is not None and models.empty_reference is not None:
        empty = {cam: ref.depth_m for cam, ref in load_empty_reference(models.empty_reference).items()}
    return DepthSuction(cfg.segments, seal, None if cell is None else cell.describe().bin, empty)


def build_pipeline(cell: Cell, models: BinpickModels, cfg: BinpickConfig) -> Pipeline:
    sense = LookThenPerceive(CameraLook(("overhead",), home=True), depth_suction_stage(cell, models, cfg))
    pick = SuctionPick(cfg.pick, after_failure="home")
    return Pipeline("binpick", sense, pick, (), empty_check(cell, models.empty_reference, cfg.empty), cfg.loop)
