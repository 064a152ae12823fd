"""Self-supervised grasp attempts (seed 003 §III-B): labelled by the cell's grip check, resumable, seeded."""

import json

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, DatasetError
from binpick.perception.grasp_angles import angle_to_bin
from binpick.synth.grasp_attempts import GraspAttemptConfig, capture_grasp_attempts, jaw_cell_config
from binpick.training.data import read_index

CFG = GraspAttemptConfig(n_attempts=12, attempts_per_scene=6, n_parts=(3, 4), patch_px=48, seed=2)


@pytest.fixture(scope="module")
def attempts(tmp_path_factory):
    return capture_grasp_attempts(tmp_path_factory.mktemp("ga") / "d", CFG)


def test_labels_are_consistent_and_come_from_the_grip_check(attempts):
    index = read_index(attempts)
    m = index.manifest
    assert m["complete"] and m["kind"] == "grasp" and m["attempts"] == 12
    assert m["n_samples"] + sum(m["skipped"].values()) == 12
    assert m["successes"] == sum(lb["success"] for lb in index.labels)
    for lb in index.labels:
        assert lb["angle_bin"] == angle_to_bin(lb["theta_rad"]) and 0 <= lb["theta_rad"] < np.pi
        assert lb["success"] == (lb["reason"] == "held")
        assert lb["part"] in ("shaver_handle", "tin_can", "soap_bar")
        img = cv2.imread(str(attempts / lb["file"]))
        assert img.shape == (48, 48, 3)


def test_same_seed_same_bytes_and_resume(attempts, tmp_path):
    again = capture_grasp_attempts(tmp_path / "d", CFG)
    assert (again / "labels.jsonl").read_bytes() == (attempts / "labels.jsonl").read_bytes()
    last = json.loads((again / "labels" / "000011.json").read_text())
    (again / "labels" / "000011.json").unlink()  # an interrupted run: only that attempt runs again
    capture_grasp_attempts(again, CFG)
    assert json.loads((again / "labels" / "000011.json").read_text()) == last
    with pytest.raises(DatasetError, match="another configuration"):
        capture_grasp_attempts(again, GraspAttemptConfig(n_attempts=12, seed=3))


def test_needs_the_jaw_and_sane_config():
    from binpick.cell.sim.config import SimCellConfig

    with pytest.raises(ConfigError, match="tool.kind=jaw"):
        capture_grasp_attempts("/nonexistent", CFG, SimCellConfig())
    with pytest.raises(ConfigError):
        GraspAttemptConfig(n_parts=(5, 2))
    assert jaw_cell_config().tool.kind == "jaw"
