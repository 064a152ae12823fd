"""Self-supervised grasp attempts (seed 003 §III-B): labelled by the grip check, seeded and resumable in a
staged cell, and run on a live bin through the Cell alone."""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.grasp_attempts import GraspAttemptConfig, capture_grasp_attempts
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError
from binpick.perception.grasp_angles import angle_to_bin
from binpick.training.data import read_index
from binpick.wiring.sim import JAW_PARTS, jaw_cell_config, sim_workcell

CFG = GraspAttemptConfig(n_attempts=6, attempts_per_scene=3, n_parts=(3, 4), patch_px=48, seed=2)


@pytest.fixture(scope="module")
def workcell():
    return sim_workcell(jaw_cell_config())


@pytest.fixture(scope="module")
def attempts(tmp_path_factory, workcell):
    return capture_grasp_attempts(tmp_path_factory.mktemp("ga") / "d", workcell, CFG)


def _check_labels(folder, n):
    index = read_index(folder)
    m = index.manifest
    assert m["complete"] and m["kind"] == "grasp" and m["attempts"] == n
    assert m["n_samples"] + sum(m["skipped"].values()) == n
    assert m["successes"] == sum(lb["success"] for lb in index.labels)
    for lb in index.labels:
        assert lb["angle_bin"] == angle_to_bin(lb["theta_rad"]) and 0 <= lb["theta_rad"] < np.pi
        assert lb["success"] == (lb["reason"] == "held")
        assert cv2.imread(str(folder / lb["file"])).shape == (48, 48, 3)
    return index


def test_labels_are_consistent_and_come_from_the_grip_check(attempts):
    index = _check_labels(attempts, 6)
    assert all(lb["part"] in JAW_PARTS and lb["light"] in CFG.lights for lb in index.labels)
    assert index.manifest["cell"] == json.loads(json.dumps(jaw_cell_config().to_dict()))


def test_same_seed_same_bytes_and_resume(attempts, workcell, tmp_path):
    again = capture_grasp_attempts(tmp_path / "d", workcell, CFG)
    assert (again / "labels.jsonl").read_bytes() == (attempts / "labels.jsonl").read_bytes()
    last = json.loads((again / "labels" / "000005.json").read_text())
    (again / "labels" / "000005.json").unlink()  # an interrupted run: only that attempt runs again
    capture_grasp_attempts(again, workcell, CFG)
    assert json.loads((again / "labels" / "000005.json").read_text()) == last
    assert (again / "manifest.json").read_bytes() == (attempts / "manifest.json").read_bytes()
    with pytest.raises(DatasetError, match="another configuration"):
        capture_grasp_attempts(again, workcell, GraspAttemptConfig(n_attempts=6, seed=3))


def test_a_cell_alone_runs_the_attempts_on_the_live_bin(workcell, tmp_path):
    """No stager, no labels (a real cell): grasps drawn from the depth image, labelled by grip_held(),
    held parts let go over the bin again."""
    workcell.stager.new_bin(7, 4)
    cfg = GraspAttemptConfig(n_attempts=4, attempts_per_scene=2, patch_px=48, seed=3)
    out = capture_grasp_attempts(tmp_path / "real", Workcell(workcell.cell), cfg)
    index = _check_labels(out, 4)
    assert index.labels and all(lb["light"] is None and lb["part"] is None for lb in index.labels)
    assert index.manifest["cell"] == json.loads(json.dumps(workcell.cell.describe().identity()))
    assert all(s.status == "in_bin" for s in workcell.labels.part_states())  # nothing left in the jaws or dropped


def test_needs_the_jaw(tmp_path):
    wc = sim_workcell(dataclasses.replace(SimCellConfig(), n_parts=1))
    with pytest.raises(ConfigError, match="tool.kind"):
        capture_grasp_attempts(tmp_path / "x", wc, CFG)
    assert jaw_cell_config().tool.kind == "jaw"
