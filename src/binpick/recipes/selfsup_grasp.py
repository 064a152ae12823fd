"""Recipe ``selfsup-grasp`` (seed 003): Mask R-CNN instances, grasp-angle patches inside the contour,
a 3-D grasp from depth, parallel-jaw picking.

One cycle (§III, Fig. 1), as stages:

1. the overhead RGB-D frame (:class:`~binpick.stages.looks.CameraLook`, the arm home);
2. :class:`~binpick.stages.grasp_instances.GraspInstances`: instance segmentation of the bin crop, the
   instances highest first (least depth at the mask's median: the top of the pile), in each
   ``n_patches`` grasp points sampled by §IV-B method 1, 2 or 3 (default 3, the contour), each scored
   at 18 angles by the self-supervised network;
3. :class:`~binpick.stages.grasp_instances.ReachableGrasp`: the best (x, y, θ) the arm reaches, eq (1)–(4);
4. :class:`~binpick.stages.jaw.JawPick`: descend, close, lift, grip check, tray.

A grasp that failed makes its instance the last choice for three cycles; the run stops when the bin
matches its empty reference, when no instance has a reachable grasp, or after four failed grasps in a row.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from binpick.cell.interface import Cell
from binpick.control.jaw_grasp import JawGraspConfig
from binpick.errors import ConfigError
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check
from binpick.recipes.selfsup_models import SelfSupModels, SelfSupOnboardingConfig
from binpick.stages.grasp_instances import GraspInstances, ReachableGrasp
from binpick.stages.jaw import JawPick
from binpick.stages.looks import CameraLook, LookThenPerceive

__all__ = ["SelfSupGraspConfig", "build_pipeline", "PICK_FAILURES"]

PICK_FAILURES = ("no_grip", "no_seal", "dropped_during_lift", "dropped_in_transport", "motion_failed")


@dataclass(frozen=True)
class SelfSupGraspConfig:
    """The recipe (lengths m, angles rad).

    Attributes:
        sampling: §IV-B's method: ``"image"`` (1), ``"box"`` (2) or ``"contour"`` (3, the paper's).
        n_patches: patches scored per grasp (Table 4: 200).
        candidates: the best this many (position, attitude) pairs are tried in turn when the best is out of
            the arm's reach (near a wall, say), in each instance, before the next instance is.
        score_threshold: instances below this segmentation score are ignored.
        loop: a failed grasp makes its instance the last choice for 3 cycles (within 3 cm: it has often
            moved); the run stops after 4 failed grasps in a row, or at once when no instance has a
            reachable grasp.
        threads: inference threads.
        seed: patch sampling draws from it.
    """

    onboarding: SelfSupOnboardingConfig = field(default_factory=SelfSupOnboardingConfig)
    sampling: Literal["image", "box", "contour"] = "contour"
    n_patches: int = 200
    candidates: int = 20
    score_threshold: float = 0.5
    grasp: JawGraspConfig = field(default_factory=JawGraspConfig)
    loop: LoopConfig = field(default_factory=lambda: LoopConfig(
        max_attempts=200, max_idle_cycles=4, max_blind_cycles=1, max_rejected_cycles=1,
        avoid=AvoidConfig(radius_m=0.03, cycles=3, policy="last", reasons=PICK_FAILURES)))
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)
    threads: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.n_patches <= 10_000:
            raise ConfigError(f"n_patches must be in 1..10000 (Table 4: 50–1000), got {self.n_patches}")


def grasp_sense(cell: Cell, models: SelfSupModels, cfg: SelfSupGraspConfig) -> LookThenPerceive:
    """The recipe's sense stage on the onboarded models."""
    from binpick.models.predictor import Predictor
    from binpick.models.storage import load_model

    perceive = GraspInstances(load_model(models.segmenter), Predictor.load(models.grasp, threads=cfg.threads),
                              models.class_names, cell.describe().bin, models.color_depth_map(), cfg.sampling,
                              cfg.n_patches, cfg.candidates, cfg.score_threshold, cfg.threads, cfg.seed)
    return LookThenPerceive(CameraLook(("overhead",), home=True), perceive)


def build_pipeline(cell: Cell, models: SelfSupModels, cfg: SelfSupGraspConfig) -> Pipeline:
    floor = cell.describe().bin.floor_z_m
    return Pipeline("selfsup-grasp", grasp_sense(cell, models, cfg), JawPick(cfg.grasp, floor),
                    (ReachableGrasp(cfg.grasp, floor, models.color_depth_map()),),
                    empty_check(cell, models.empty_reference, cfg.empty), cfg.loop)
