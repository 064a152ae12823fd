"""Recipe names → how to onboard them and the pipeline they run (one entry per published system, and
compositions of their stages)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from binpick.cell.interface import Cell
from binpick.config_override import apply_overrides
from binpick.errors import UnknownNameError
from binpick.pipeline.pipeline import Pipeline
from binpick.pipeline.stages import Onboard, Perceive

__all__ = ["RECIPES", "get_recipe", "RecipeEntry", "CellNeeds", "JAW_PARTS", "POSE_PART"]

Say = Callable[[str], None]
JAW_PARTS: tuple[str, ...] = ("shaver_handle", "tin_can", "soap_bar")  # seed 003's: handle, can, soap
POSE_PART = "octagonal_prism"  # seed 001 learns one rotationally symmetric part


@dataclass(frozen=True)
class CellNeeds:
    """What a recipe needs of the cell: its tool, and a separate depth sensor (``(width, height)``) on the
    overhead camera, as seed 003's Kinect has."""

    tool_kind: str = "suction"
    overhead_depth_px: tuple[int, int] | None = None


@dataclass(frozen=True)
class RecipeEntry:
    """One recipe.

    Attributes:
        config_type: its configuration dataclass (``key=value`` overrides apply to it).
        onboard: ``(workcell, config, parts, say) → models`` (cached).
        build: ``(cell, models, config) → Pipeline``.
        default_parts: what a run puts in the bin when no part is named.
        needs: the cell it needs.
        files: ``(model folder or None, config) → Perceive`` for perception on image files
            (``binpick detect``); None: the recipe's perception drives the robot and cannot run on files.
        manual_labels: ``config → count`` of the labelled images a real cell would need labelled by hand
            (the cell labels them from its own truth; synthesis and the robot's own attempts need none).
    """

    name: str
    seed_paper: str
    summary: str
    config_type: type
    onboard: Onboard
    build: Callable[[Cell, Any, Any], Pipeline]
    default_parts: tuple[str, ...] = ("cuboid",)
    needs: CellNeeds = CellNeeds()
    files: Callable[[Path | None, Any], Perceive] | None = None
    manual_labels: Callable[[Any], int] = lambda _cfg: 0

    def config(self, overrides: list[str] | None = None) -> Any:
        """The recipe's configuration with ``key=value`` overrides applied."""
        return apply_overrides(self.config_type(), list(overrides or []))


def _two_level() -> dict:
    from binpick.recipes.two_level import TwoLevelRecipeConfig, build_pipeline
    from binpick.recipes.two_level_models import onboard

    return {"config_type": TwoLevelRecipeConfig, "build": build_pipeline,
            "onboard": lambda w, c, parts, say: onboard(w, c.onboarding, parts, say)}


def _unet_watershed() -> dict:
    from binpick.recipes.unet_models import onboard_unet
    from binpick.recipes.unet_watershed import UNetWatershedConfig, build_pipeline, file_perception

    return {"config_type": UNetWatershedConfig, "build": build_pipeline, "files": file_perception,
            "onboard": lambda w, c, parts, say: onboard_unet(w, c.onboarding, parts, say),
            "manual_labels": lambda c: c.onboarding.capture.n_images}  # seed 002 labels its images online


def _pose_hierarchy() -> dict:
    from binpick.recipes.pose_hierarchy import PoseHierarchyRecipeConfig, build_pipeline
    from binpick.recipes.pose_hierarchy_models import onboard_pose_hierarchy

    return {"config_type": PoseHierarchyRecipeConfig, "build": build_pipeline,
            "onboard": lambda w, c, parts, say: onboard_pose_hierarchy(w, c.onboarding, parts, say),
            # the HOG detector's boxed training scenes (the thesis: 53 positive windows by hand)
            "manual_labels": lambda c: c.onboarding.detector_capture.n_scenes - c.onboarding.detector_test_scenes}


def _selfsup_grasp() -> dict:
    from binpick.recipes.selfsup_grasp import SelfSupGraspConfig, build_pipeline
    from binpick.recipes.selfsup_models import onboard_selfsup

    return {"config_type": SelfSupGraspConfig, "build": build_pipeline,
            "onboard": lambda w, c, parts, say: onboard_selfsup(w, c.onboarding, parts, say),
            "manual_labels": lambda c: c.onboarding.bins.n_images}  # the segmenter's masks; grasps are the robot's


def _watershed_stereo() -> dict:
    from binpick.recipes.watershed_stereo import (
        WatershedStereoConfig,
        build_pipeline,
        onboard,
    )

    return {"config_type": WatershedStereoConfig, "build": build_pipeline, "onboard": onboard,
            "manual_labels": lambda c: c.watershed.onboarding.capture.n_images}


def _binpick() -> dict:
    from binpick.recipes.binpick import BinpickConfig, build_pipeline, depth_suction_stage, onboard

    return {"config_type": BinpickConfig, "build": build_pipeline, "onboard": onboard,
            "files": lambda _model, cfg: depth_suction_stage(None, None, cfg)}


def _binpick_jaw() -> dict:
    from binpick.recipes.binpick_jaw import BinpickJawConfig, build_pipeline, onboard

    return {"config_type": BinpickJawConfig, "build": build_pipeline, "onboard": onboard}


RECIPES: dict[str, RecipeEntry] = {
    "binpick": RecipeEntry("binpick", "ours", "no training: class-agnostic depth segments, seal-scored suction "
                           "sites, uncovered and highest first, suction", **_binpick()),
    "binpick-jaw": RecipeEntry("binpick-jaw", "ours", "binpick's jaw mode, no training: class-agnostic depth "
                               "segments closed across their narrow side where the depth shows room for the "
                               "fingers, parallel jaws", default_parts=JAW_PARTS, needs=CellNeeds("jaw"),
                               **_binpick_jaw()),
    "two-level": RecipeEntry("two-level", "000", "CFN locator on the overhead image, U-Net on the wrist pair, "
                             "stereo servo, suction", **_two_level()),
    "unet-watershed": RecipeEntry("unet-watershed", "002", "5-class U-Net on the overhead RGB-D image, distance "
                                  "transform + watershed instances, pick point from depth, suction, sort by class",
                                  default_parts=("cuboid", "octagonal_prism"), **_unet_watershed()),
    "pose-hierarchy": RecipeEntry("pose-hierarchy", "001", "HOG detector and pose CNNs on the wrist_center camera, "
                                  "occlusion CNN on close pairs, select / pick / align hierarchy, suction",
                                  default_parts=(POSE_PART,), **_pose_hierarchy()),
    "selfsup-grasp": RecipeEntry("selfsup-grasp", "003", "Mask R-CNN instances on the overhead RGB-D image, "
                                 "self-supervised grasp-angle patches inside the contour, parallel jaws",
                                 default_parts=JAW_PARTS, needs=CellNeeds("jaw", (320, 240)), **_selfsup_grasp()),
    "watershed-stereo": RecipeEntry("watershed-stereo", "002+000", "seed 002's watershed instances on the "
                                    "overhead RGB-D image, each refined by seed 000's wrist stereo look, suction",
                                    default_parts=("cuboid", "octagonal_prism"), **_watershed_stereo()),
}


def get_recipe(name: str) -> RecipeEntry:
    if name not in RECIPES:
        raise UnknownNameError("recipe", name, RECIPES)
    return RECIPES[name]
