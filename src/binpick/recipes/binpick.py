"""Recipe ``binpick``: suction with no training, for any part.

As stages: overhead RGB-D capture (arm home) → :class:`~binpick.stages.depth_suction.DepthSuction`
(class-agnostic depth segments, the empty bin's depth as the support, seal-scored sites; uncovered, then
highest, then best sealed first) → :class:`~binpick.stages.suction.SuctionPick` (along the site's normal,
into the tray; after a failed pick the arm leaves the camera's view). When nothing can be picked and the
bin is not empty, :class:`~binpick.stages.depth_nudge.DepthNudge` presses the highest thing over (a part
on its edge or leaning on a wall). Onboarding is the cell's empty-bin reference and one look with the arm
at the tray (the next look is taken from there when it hides nothing): nothing is learnt, so a new part
is picked at once.

Learned mode (``mode=learned``), for sorting by class: onboarding also teaches a small U-Net the parts from
their CAD meshes, rendered in the cell in random bins under the cell's light presets and labelled by the
renderer (no manual label), and :class:`~binpick.stages.class_vote.ClassVote` names each depth segment by
the vote of its pixels; the parts go to their class's slot in the tray. The instances and the pick points
still come from the depth.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from binpick.cell.interface import Cell
from binpick.collect.bin_captures import BinCaptureConfig
from binpick.collect.clear_view import clear_of_view
from binpick.collect.empty_reference import load_empty_reference
from binpick.collect.workcell import Workcell
from binpick.control.nudge import NudgeConfig
from binpick.control.suction_pick import SuctionPickConfig
from binpick.errors import ConfigError
from binpick.models.predictor import Predictor
from binpick.perception.depth_segments import DepthSegmentConfig
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.gripper_sweep import suction_tool_capsules
from binpick.perception.networks import unet_classes
from binpick.perception.suction_seal import SealConfig
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check, onboard_empty_reference
from binpick.recipes.unet_models import UNetModel, UNetOnboardingConfig, onboard_unet
from binpick.stages.class_vote import ClassVote
from binpick.stages.depth_nudge import DepthNudge
from binpick.stages.depth_suction import DepthSuction
from binpick.stages.gripper_clearance import GripperClearance
from binpick.stages.looks import CameraLook, LookThenPerceive
from binpick.stages.suction import SuctionPick
from binpick.training.config import default_train_config
from binpick.training.outcome_scorer import load_outcome_scorer

__all__ = ["BinpickConfig", "BinpickModels", "onboard", "depth_suction_stage", "build_pipeline"]


def learned_onboarding() -> UNetOnboardingConfig:
    """Learned mode's U-Net: it only names instances the depth found (a vote over each), so a small input,
    a few rendered bins and a short schedule do. Measured on the five built-in suction parts mixed: 105 s of
    onboarding on 2 cores, 35 of 37 delivered parts in their class's slot (20 bins and 40 epochs: 35 s, but
    23 of 48)."""
    return UNetOnboardingConfig(capture=BinCaptureConfig(n_images=40, n_parts=(6, 16)),
                                train=default_train_config("unet", input_size=(224, 176), epochs=100))


@dataclass(frozen=True)
class BinpickConfig:
    # Against the empty bin's smoothed depth a 4 mm plate stands out (the sensor's noise is ~1.5 mm per pixel).
    segments: DepthSegmentConfig = field(default_factory=lambda: DepthSegmentConfig(empty_tolerance_m=0.0016))
    # cup_radius_m follows the cell's tool. Over three quick comparisons (seeds 0-2, 567 attempts), sites
    # scoring under 0.85 were picked 8 times in 14 and sites tilted 30-35° 11 times in 18 (under 30°: 531 in
    # 542); with min_score 0.8 and 30° the success went 96.0/97.8/96.6 → 97.5/97.9/99.5 % and the clearance
    # 88.2/81.4/77.7 → 90.0/83.2/85.9 % (bench compare --quick --set seed=0|1|2): such parts are left for later
    # or pressed flat instead
    seal: SealConfig = field(default_factory=lambda: SealConfig(min_score=0.8))
    max_tilt_deg: float = 30.0
    # also cut surfaces at the colour image's edges: mixtures picked 55/58 against 52/60, but stacked brackets
    # under strong light 4/20 against 17/20 (bench compare), so off until that is understood
    colour_edges: bool = False
    # Faster than the seeds' shared defaults, within the arm's limits: a short stand-off (the depth gives the
    # surface to a few millimetres), a quicker guarded descent (the descent stops at the seal), a short release,
    # the place at the transit height (no lift before the next pick) and a straight move from the tray to the
    # stand-off where the workspace allows it.
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(
        overtravel_m=0.01, approach_m=0.06, descend_speed_m_s=0.15, lift_speed_m_s=0.5, transit_speed_m_s=1.0,
        release_wait_s=0.15, place_z_m=0.26, direct_approach=True))
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=3, avoid=AvoidConfig(radius_m=0.02, cycles=4, policy="last", max_spots=4)))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)
    depth_stride_px: int = 2  # perception on every 2nd pixel each way: ~2 mm apart at 1 m, a quarter of the work
    nudge: bool = True  # when nothing can be picked and the bin is not empty, press the highest thing over
    nudge_press: NudgeConfig = field(default_factory=NudgeConfig)
    look_from_tray: bool = True  # capture at the tray after a place, where onboarding measured the arm out of view
    # "zero": no training, every part to the tray's place; "learned": a U-Net taught from the parts' meshes
    # rendered in the cell names each instance, and each class goes to its own slot
    mode: Literal["zero", "learned"] = "zero"
    learned: UNetOnboardingConfig = field(default_factory=learned_onboarding)
    sort_spacing_m: float = 0.15  # class k is placed this far from class k ± 1 along the tray's x axis
    threads: int = 1  # the U-Net's inference threads
    # the cup, the rod and the camera bar swept along the planned approach and retreat against the depth
    gripper_check: bool = True
    # learning from failures: a scorer fitted on the cell's own logged attempts (binpick bench learning fits
    # one between bins); a site it gives under demote_below chance of success is tried after the others
    outcome_scorer: str | None = None
    demote_below: float = 0.5

    def __post_init__(self) -> None:
        if self.mode not in ("zero", "learned"):
            raise ConfigError(f"binpick: mode must be zero or learned, got {self.mode!r}")


@dataclass(frozen=True)
class BinpickModels:
    """What onboarding made: the empty-bin reference folder (None for a cell without a fixed depth camera),
    whether the arm at the tray hides nothing of the bin from the overhead camera (measured), and in
    learned mode the U-Net that names the classes."""

    empty_reference: Path | None
    tray_out_of_view: bool = False
    unet: UNetModel | None = None

    @property
    def root(self) -> Path | None:
        return self.empty_reference


def onboard(work: Workcell, cfg: BinpickConfig, parts: tuple[str, ...],
            say: Callable[[str], None] = lambda _m: None) -> BinpickModels:
    """Zero training: only the empty bin's reference depth (cached per cell), and a look with the arm at
    the tray (a few seconds, not cached: the arm's view can change with the tool)."""
    reference = onboard_empty_reference(work, say)
    unet = onboard_unet(work, cfg.learned, parts, say, empty_reference=False) if cfg.mode == "learned" else None
    clear = False
    if cfg.look_from_tray and reference is not None and "overhead" in work.cell.camera_names:
        view = clear_of_view(work.cell, "overhead", (*cfg.pick.place_xy_m, cfg.pick.place_z_m))
        clear = view.clear
        say(f"arm at the tray: {'out of' if clear else 'in'} the overhead camera's view of the bin "
            f"({100 * view.pose_share:.1f} % of its pixels changed, {100 * view.noise_share:.1f} % between two "
            "looks from home)")
    return BinpickModels(reference, clear, unet)


def depth_suction_stage(cell: Cell | None, models: BinpickModels | None, cfg: BinpickConfig) -> DepthSuction:
    """The perceive stage for ``cell`` (None: image files, the whole image, no support reference)."""
    seal = cfg.seal
    if cell is not None:
        radius = cell.describe().tool.params.get("cup_radius_m")
        seal = dataclasses.replace(seal, cup_radius_m=float(radius)) if radius else seal
    empty = None
    if models is not None and models.empty_reference is not None:
        empty = {cam: ref.depth_m for cam, ref in load_empty_reference(models.empty_reference).items()}
    scorer = None if cfg.outcome_scorer is None else load_outcome_scorer(Path(cfg.outcome_scorer))
    return DepthSuction(cfg.segments, seal, None if cell is None else cell.describe().bin, empty,
                        stride_px=cfg.depth_stride_px, max_tilt_deg=cfg.max_tilt_deg, colour_edges=cfg.colour_edges,
                        outcome_scorer=scorer, demote_below=cfg.demote_below)


def build_pipeline(cell: Cell, models: BinpickModels, cfg: BinpickConfig) -> Pipeline:
    clear = ((*cfg.pick.place_xy_m, cfg.pick.place_z_m),) if models.tray_out_of_view else ()
    perceive = depth_suction_stage(cell, models, cfg)
    pick = SuctionPick(cfg.pick, after_failure="home")
    if models.unet is not None:
        names = models.unet.class_names
        perceive = ClassVote(perceive, unet_classes(Predictor.load(models.unet.model, threads=cfg.threads)), names)
        pick = SuctionPick(cfg.pick, sort_classes=names, sort_spacing_m=cfg.sort_spacing_m, after_failure="home")
    sense = LookThenPerceive(CameraLook(("overhead",), home=True, clear_positions_m=clear), perceive)
    recover = None
    if cfg.nudge and models.empty_reference is not None:
        refs = load_empty_reference(models.empty_reference)
        recover = DepthNudge({cam: ref.depth_m for cam, ref in refs.items()}, cell.describe().bin, cfg.nudge_press)
    refine = (GripperClearance(suction_tool_capsules(cell.describe().tool.params), cfg.pick),) \
        if cfg.gripper_check else ()
    return Pipeline("binpick", sense, pick, refine, empty_check(cell, models.empty_reference, cfg.empty), cfg.loop,
                    recover)
