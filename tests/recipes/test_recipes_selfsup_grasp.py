"""Recipe ``selfsup-grasp`` end to end on tiny budgets: eq (1) calibration, bin captures → Mask R-CNN,
self-supervised attempts → grasp-angle network, cached; then a run in a fresh bin with the same JSON
fields as the other recipes. The quality of the models is the bench's business, not this test's."""

import dataclasses

import pytest

from binpick.bench.selfsup_grasp_bench import KnownGrasps, pose_errors, table_rows
from binpick.cell.sim.cell import SimCell
from binpick.recipes.selfsup_grasp import SelfSupGraspConfig, run_selfsup_grasp
from binpick.recipes.selfsup_models import SelfSupOnboardingConfig, onboard_selfsup, selfsup_key
from binpick.synth.bin_captures import BinCaptureConfig
from binpick.synth.grasp_attempts import GraspAttemptConfig, jaw_cell_config
from binpick.training.config import default_train_config
from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig

import numpy as np

TINY = SelfSupOnboardingConfig(
    bins=BinCaptureConfig(n_images=4, n_parts=(2, 3)),
    segmenter=MaskRCNNTrainConfig(epochs=1, input_size=(160, 128), warmup_steps=2),
    attempts=GraspAttemptConfig(n_attempts=24, attempts_per_scene=12, n_parts=(2, 3), patch_px=48),
    grasp=default_train_config("grasp", epochs=1))


@pytest.mark.slow
def test_onboarding_is_cached_and_a_run_reports_every_field(tmp_path):
    cell_cfg = jaw_cell_config()
    models = onboard_selfsup(cell_cfg, TINY, root=tmp_path)
    assert models.color_depth.is_file() and models.color_depth_map() is not None
    done = models.done
    assert done["attempts"]["attempts"] == 24 and set(done["metrics"]) == {"segmenter", "grasp"}
    assert onboard_selfsup(cell_cfg, TINY, root=tmp_path).root == models.root  # cached: no work the second time
    cfg = SelfSupGraspConfig(onboarding=TINY, n_patches=20, score_threshold=0.0, max_attempts=2, max_idle_cycles=2)
    cell = SimCell(dataclasses.replace(cell_cfg, n_parts=2, seed=5))
    report = run_selfsup_grasp(cell, cell, models, cfg)
    assert report.attempts <= 2 and report.remaining + report.in_tray + report.lost >= 2 - report.picked
    for rec in report.records:
        assert rec.inference_s is not None and rec.inference_s > 0


def test_key_needs_the_jaw():
    from binpick.cell.sim.config import SimCellConfig
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError, match="tool.kind=jaw"):
        selfsup_key(SimCellConfig(), TINY)
    assert selfsup_key(jaw_cell_config(), TINY) != selfsup_key(jaw_cell_config(depth_size_px=None), TINY)


def test_pose_errors_and_table_rows_by_hand():
    known = KnownGrasps(1, np.array([[0.0, 0.0, 0.0], [0.010, 0.0, 0.0], [0.050, 0.0, 0.0]]),
                        np.radians([0.0, 90.0, 45.0]), 10)
    pos, att = pose_errors(np.array([0.004, 0.003, 0.0]), np.radians(80.0), known, near_mm=10.0)
    assert pos == pytest.approx(5.0)  # 3-4-5 to the first
    assert att == pytest.approx(10.0)  # the 90° grasp 6.7 mm away is near enough
    pos, att = pose_errors(np.array([0.050, 0.0, 0.0]), np.radians(170.0), known, near_mm=10.0)
    assert pos == pytest.approx(0.0) and att == pytest.approx(55.0)  # 170° vs 45° mod 180
    rows = table_rows([(5.0, 10.0), (40.0, 5.0), (10.0, 25.0), (1.0, 1.0)], 30.0, 20.0)
    assert rows["position_success"] == 0.75 and rows["attitude_success"] == 0.75 and rows["pose_success"] == 0.5
    assert rows["position_error_mm"] == pytest.approx(14.0)
