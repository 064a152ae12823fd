"""Every registered recipe onboards itself (on tiny budgets) and then runs to its own end on a cell that
exposes nothing but the Cell protocol: no attribute of the simulator, no ground truth."""

import dataclasses

import pytest

from binpick.bench.recipe_picks import flat_record
from binpick.cell.protocol_only import ProtocolOnly
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.bin_captures import BinCaptureConfig
from binpick.collect.detector_captures import DetectorCaptureConfig
from binpick.collect.grasp_config import GraspAttemptConfig
from binpick.collect.occlusion_captures import OcclusionCaptureConfig
from binpick.collect.pose_config import PoseCaptureConfig
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.record import STOP_REASONS
from binpick.recipes.pose_hierarchy_models import PoseHierarchyOnboardingConfig
from binpick.recipes.registry import RECIPES, get_recipe
from binpick.recipes.selfsup_models import SelfSupOnboardingConfig
from binpick.recipes.two_level_models import OnboardingConfig
from binpick.recipes.unet_models import UNetOnboardingConfig
from binpick.training.config import default_train_config
from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig
from binpick.wiring.sim import recipe_cell_config, sim_workcell

TWO_LEVEL = OnboardingConfig(lights=("strong",), backgrounds=1, board_views=4, part_poses=1, wrist_positions=1,
                             level1_samples=48, level2_samples=24,
                             locator=default_train_config("locator", epochs=1),
                             segmenter=default_train_config("segmenter", epochs=1))
UNET = UNetOnboardingConfig(capture=BinCaptureConfig(n_images=3, n_parts=(2, 3)),
                            train=default_train_config("unet", epochs=1, input_size=(160, 128)))
POSE = PoseHierarchyOnboardingConfig(
    detector_capture=DetectorCaptureConfig(n_scenes=3), detector_test_scenes=1,
    pose_capture=PoseCaptureConfig(n_samples=24), occlusion_capture=OcclusionCaptureConfig(n_scenes=2),
    normal=default_train_config("normal", epochs=1), position=default_train_config("position", epochs=1),
    occlusion=default_train_config("occlusion", epochs=1))
SELFSUP = SelfSupOnboardingConfig(
    bins=BinCaptureConfig(n_images=3, n_parts=(2, 3)),
    segmenter=MaskRCNNTrainConfig(epochs=1, input_size=(160, 128), warmup_steps=2),
    attempts=GraspAttemptConfig(n_attempts=12, attempts_per_scene=6, n_parts=(2, 3), patch_px=48),
    grasp=default_train_config("grasp", epochs=1))


def _tiny(name: str, cfg):
    """The recipe's config with tiny onboarding and a short loop (the models' quality is the bench's
    business, not this test's)."""
    def short(loop):
        return dataclasses.replace(loop, max_attempts=2, max_idle_cycles=2, looks_per_cycle=min(loop.looks_per_cycle, 2))
    if name == "two-level":
        return dataclasses.replace(cfg, onboarding=TWO_LEVEL, loop=short(cfg.loop))
    if name == "unet-watershed":
        return dataclasses.replace(cfg, onboarding=UNET, loop=short(cfg.loop))
    if name == "pose-hierarchy":
        return dataclasses.replace(cfg, onboarding=POSE, loop=short(cfg.loop),
                                   controller=dataclasses.replace(cfg.controller, max_align_iterations=2))
    if name == "selfsup-grasp":
        return dataclasses.replace(cfg, onboarding=SELFSUP, n_patches=20, score_threshold=0.0, loop=short(cfg.loop))
    if name in ("binpick", "binpick-jaw"):  # no training: its onboarding is the empty bin's reference alone
        return dataclasses.replace(cfg, loop=short(cfg.loop))
    if name == "watershed-stereo":
        return dataclasses.replace(cfg, watershed=dataclasses.replace(cfg.watershed, onboarding=UNET,
                                                                      loop=short(cfg.watershed.loop)),
                                   stereo=dataclasses.replace(cfg.stereo, onboarding=TWO_LEVEL))
    raise AssertionError(f"recipe {name} has no tiny configuration in this test: add one")


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RECIPES))
def test_recipe_runs_to_its_end_through_the_cell_protocol_alone(name, tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    entry = get_recipe(name)
    cell_cfg = recipe_cell_config(SimCellConfig(parts=entry.default_parts, n_parts=2, seed=3),
                                  entry.needs.tool_kind, entry.needs.overhead_depth_px)
    cfg = _tiny(name, entry.config())
    models = entry.onboard(sim_workcell(cell_cfg), cfg, cell_cfg.parts, lambda _m: None)
    sim = SimCell(dataclasses.replace(cell_cfg, seed=5))
    cell = ProtocolOnly(sim)
    with pytest.raises(AttributeError, match="only the Cell protocol"):
        cell.part_states  # noqa: B018 - the wrapper hides the ground truth
    run = run_pipeline(cell, entry.build(cell, models, cfg))
    assert run.stop_reason in STOP_REASONS and run.cycles >= 1
    assert run.attempts <= 2
    assert all(flat_record(r)["stage"] for r in run.records)
    assert sim.safety_counters()["workspace_violations"] == 0
