"""Recipe ``selfsup-grasp`` on tiny budgets: eq (1) calibration, bin captures → Mask R-CNN, self-supervised
attempts → grasp-angle network, cached; the cache key needs the jaw; the bench's pose errors by hand. (The
run through the Cell protocol alone: tests/recipes/test_recipes_protocol_only.py.)"""

import numpy as np
import pytest

from binpick.bench.selfsup_grasp_bench import KnownGrasps, pose_errors, table_rows
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.bin_captures import BinCaptureConfig
from binpick.collect.grasp_config import GraspAttemptConfig
from binpick.errors import ConfigError
from binpick.recipes.selfsup_models import (
    SelfSupOnboardingConfig,
    onboard_selfsup,
    selfsup_key,
)
from binpick.training.config import default_train_config
from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig
from binpick.wiring.sim import JAW_PARTS, jaw_cell_config, sim_workcell

TINY = SelfSupOnboardingConfig(
    bins=BinCaptureConfig(n_images=4, n_parts=(2, 3)),
    segmenter=MaskRCNNTrainConfig(epochs=1, input_size=(160, 128), warmup_steps=2),
    attempts=GraspAttemptConfig(n_attempts=24, attempts_per_scene=12, n_parts=(2, 3), patch_px=48),
    grasp=default_train_config("grasp", epochs=1))


@pytest.mark.slow
def test_onboarding_is_cached(tmp_path):
    work = sim_workcell(jaw_cell_config())
    models = onboard_selfsup(work, TINY, JAW_PARTS, root=tmp_path)
    assert models.color_depth.is_file() and models.color_depth_map() is not None
    done = models.done
    assert done["attempts"]["attempts"] == 24 and set(done["metrics"]) == {"segmenter", "grasp"}
    assert models.empty_reference is not None and (models.empty_reference / "overhead.json").is_file()
    said = []
    again = onboard_selfsup(work, TINY, JAW_PARTS, say=said.append, root=tmp_path)
    assert again.root == models.root and any("found in the cache" in m for m in said)  # no work the second time


def test_key_needs_the_jaw():
    with pytest.raises(ConfigError, match="tool.kind=jaw"):
        selfsup_key(sim_workcell(SimCellConfig(n_parts=0)), JAW_PARTS, TINY)
    assert selfsup_key(sim_workcell(jaw_cell_config()), JAW_PARTS, TINY) != \
        selfsup_key(sim_workcell(jaw_cell_config(depth_size_px=None)), JAW_PARTS, TINY)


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
