"""Recipe names → how to run them in the cell (one entry per published system, plus ours later)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from binpick.errors import UnknownNameError
from binpick.synth.grasp_attempts import JAW_PARTS, jaw_cell_config
from binpick.synth.pose_captures import DEFAULT_PART

__all__ = ["RECIPES", "get_recipe", "RecipeEntry"]


@dataclass(frozen=True)
class RecipeEntry:
    name: str
    seed_paper: str
    summary: str
    make_policy: Callable  # (cell config, overrides, say) → Policy for binpick.control.pick_run.run_episodes
    default_parts: tuple[str, ...] = ("cuboid",)  # what `binpick run` puts in the bin without --part
    # the recipe's cell: its tool and sensors, applied before the --cell overrides (None: the default cell)
    prepare_cell: Callable | None = None


def _two_level(cell_cfg, overrides, say):
    from binpick.config_override import apply_overrides
    from binpick.recipes.onboarding import onboard
    from binpick.recipes.two_level import TwoLevelRecipeConfig, run_two_level

    cfg = apply_overrides(TwoLevelRecipeConfig(), list(overrides or []))
    models = onboard(cell_cfg, cfg.onboarding, say)
    return (lambda cell, on_attempt: run_two_level(cell, cell, models, cfg, on_attempt)), cfg, models


def _unet_watershed(cell_cfg, overrides, say):
    from binpick.config_override import apply_overrides
    from binpick.recipes.unet_models import onboard_unet
    from binpick.recipes.unet_watershed import UNetWatershedConfig, run_unet_watershed

    cfg = apply_overrides(UNetWatershedConfig(), list(overrides or []))
    model = onboard_unet(cell_cfg, cfg.onboarding, say)
    return (lambda cell, on_attempt: run_unet_watershed(cell, cell, model, cfg, on_attempt)), cfg, model


def _pose_hierarchy(cell_cfg, overrides, say):
    from binpick.config_override import apply_overrides
    from binpick.recipes.pose_hierarchy import (
        PoseHierarchyRecipeConfig,
        onboard_pose_hierarchy,
        run_pose_hierarchy,
    )

    cfg = apply_overrides(PoseHierarchyRecipeConfig(), list(overrides or []))
    models = onboard_pose_hierarchy(cell_cfg, cfg.onboarding, say)
    return (lambda cell, on_attempt: run_pose_hierarchy(cell, cell, models, cfg, on_attempt)), cfg, models


def _selfsup_grasp(cell_cfg, overrides, say):
    from binpick.config_override import apply_overrides
    from binpick.recipes.selfsup_grasp import SelfSupGraspConfig, run_selfsup_grasp
    from binpick.recipes.selfsup_models import onboard_selfsup

    cfg = apply_overrides(SelfSupGraspConfig(), list(overrides or []))
    models = onboard_selfsup(cell_cfg, cfg.onboarding, say)
    return (lambda cell, on_attempt: run_selfsup_grasp(cell, cell, models, cfg, on_attempt)), cfg, models


RECIPES: dict[str, RecipeEntry] = {
    "two-level": RecipeEntry("two-level", "000", "CFN locator on the overhead image, U-Net on the wrist pair, "
                             "stereo servo, suction", _two_level),
    "unet-watershed": RecipeEntry("unet-watershed", "002", "5-class U-Net on the overhead RGB-D image, distance "
                                  "transform + watershed instances, pick point from depth, suction, sort by class",
                                  _unet_watershed, default_parts=("cuboid", "octagonal_prism")),
    "pose-hierarchy": RecipeEntry("pose-hierarchy", "001", "HOG detector and pose CNNs on the wrist_center camera, "
                                  "occlusion CNN on close pairs, select / pick / align hierarchy, suction",
                                  _pose_hierarchy, default_parts=(DEFAULT_PART,)),
    "selfsup-grasp": RecipeEntry("selfsup-grasp", "003", "Mask R-CNN instances on the overhead RGB-D image, "
                                 "self-supervised grasp-angle patches inside the contour, parallel jaws",
                                 _selfsup_grasp, default_parts=JAW_PARTS,
                                 prepare_cell=lambda c: jaw_cell_config(c, c.parts)),
}


def get_recipe(name: str) -> RecipeEntry:
    if name not in RECIPES:
        raise UnknownNameError("recipe", name, RECIPES)
    return RECIPES[name]
