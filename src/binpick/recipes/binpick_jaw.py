"""Recipe ``binpick-jaw``: binpick's jaw mode, a parallel-jaw gripper with no training, for any part.

As stages: overhead RGB-D capture (arm home) → :class:`~binpick.stages.depth_jaw.DepthJaw` (the same
class-agnostic depth segments as binpick's suction, each closed across its narrow side where the stroke
takes it and the depth shows room for both fingers; uncovered, then highest, then narrowest first) →
:class:`~binpick.stages.jaw.JawPick` (the jaws opened just wide enough, straight down, close, lift, grip
check, tray). Onboarding is the cell's empty-bin reference: nothing is learnt.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

from binpick.cell.interface import Cell
from binpick.collect.empty_reference import load_empty_reference
from binpick.collect.workcell import Workcell
from binpick.control.jaw_grasp import JawGraspConfig
from binpick.errors import ConfigError
from binpick.perception.depth_segments import DepthSegmentConfig
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.jaw_sites import JawSiteConfig
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.binpick import BinpickModels
from binpick.recipes.empty_reference import empty_check, onboard_empty_reference
from binpick.stages.depth_jaw import DepthJaw
from binpick.stages.depth_suction import DepthSuction
from binpick.stages.jaw import JawPick
from binpick.stages.looks import CameraLook, LookThenPerceive

__all__ = ["BinpickJawConfig", "onboard", "build_pipeline"]


@dataclass(frozen=True)
class BinpickJawConfig:
    """The jaw mode (metres). ``sites.depth_m`` and ``sites.floor_clearance_m`` follow ``jaw`` (where the
    finger tips go is the grasp's setting)."""

    segments: DepthSegmentConfig = field(default_factory=lambda: DepthSegmentConfig(empty_tolerance_m=0.0016))
    sites: JawSiteConfig = field(default_factory=JawSiteConfig)
    jaw: JawGraspConfig = field(default_factory=JawGraspConfig)
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=3, avoid=AvoidConfig(radius_m=0.03, cycles=3, policy="last", max_spots=4)))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)
    depth_stride_px: int = 2


def onboard(work: Workcell, cfg: BinpickJawConfig, parts: tuple[str, ...],
            say: Callable[[str], None] = lambda _m: None) -> BinpickModels:
    """Zero training: only the empty bin's reference depth (cached per cell)."""
    return BinpickModels(onboard_empty_reference(work, say))


def build_pipeline(cell: Cell, models: BinpickModels, cfg: BinpickJawConfig) -> Pipeline:
    d = cell.describe()
    if d.tool.kind != "jaw":
        raise ConfigError(f"recipe binpick-jaw picks with a parallel-jaw gripper, but this cell's tool is the "
                          f"{d.tool.kind} one; configure the jaws (tool.kind=jaw) or use recipe binpick")
    empty = None
    if models.empty_reference is not None:
        empty = {cam: ref.depth_m for cam, ref in load_empty_reference(models.empty_reference).items()}
    p = d.tool.params
    sites = dataclasses.replace(cfg.sites, depth_m=cfg.jaw.depth_below_surface_m,
                                floor_clearance_m=cfg.jaw.floor_clearance_m)
    perceive = DepthJaw(DepthSuction(cfg.segments, bin=d.bin, empty_m=empty, stride_px=cfg.depth_stride_px),
                        d.bin.floor_z_m, float(p["jaw_max_opening_m"]), float(p["finger_width_m"]),
                        float(p["finger_thickness_m"]), sites)
    sense = LookThenPerceive(CameraLook(("overhead",), home=True), perceive)
    return Pipeline("binpick-jaw", sense, JawPick(cfg.jaw, d.bin.floor_z_m), (),
                    empty_check(cell, models.empty_reference, cfg.empty), cfg.loop)
