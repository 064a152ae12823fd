"""The occlusion dataset: the label rule, labels against the cell's visibility, determinism, refusals."""

import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.occlusion_captures import (
    OcclusionCaptureConfig,
    capture_occlusion_dataset,
    occlusion_label,
)
from binpick.collect.pose_config import CAMERA
from binpick.collect.pose_views import pose_camera, tool_camera
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError
from binpick.training.data import read_index
from binpick.wiring.sim import pose_cell_config, sim_workcell

CFG = OcclusionCaptureConfig(n_scenes=1, n_parts=(22, 22), lights=("strong",), seed=2)


@pytest.fixture(scope="module")
def workcell():
    return sim_workcell(pose_cell_config(SimCellConfig(), n_parts=CFG.n_parts[0]))


def test_occlusion_label_rule():
    occ = {1: (2,), 2: (), 3: (4,), 4: (3,)}
    assert occlusion_label(1, 2, occ) == "right" and occlusion_label(2, 1, occ) == "left"
    assert occlusion_label(2, 5, occ) == "same" and occlusion_label(3, 4, occ) is None


def test_occlusion_labels_agree_with_the_cells_visibility_and_repeat(workcell, tmp_path):
    out = capture_occlusion_dataset(tmp_path / "occ", workcell, CFG)
    index = read_index(out)
    assert index.manifest["kind"] == "occlusion" and len(index.labels) >= 3
    scene = json.loads((out / "scenes" / "000000.json").read_text())
    workcell.stager.new_bin(scene["seed"], 22)  # the scene again, seen from the same pose
    _, T_tc = tool_camera(workcell.cell, CAMERA)
    assert pose_camera(workcell.stager, np.asarray(scene["T_base_camera"]), T_tc)
    vis = workcell.labels.visibility(CAMERA)
    for lb in index.labels:
        a, b = lb["part_a"], lb["part_b"]
        want = "right" if b in vis[a].occluded_by else "left" if a in vis[b].occluded_by else "same"
        assert lb["occlusion"] == want and lb["class"] == ["left", "right", "same"].index(want)
        assert cv2.imread(str(out / lb["file"])).shape == (32, 32, 3)
    assert {lb["occlusion"] for lb in index.labels} - {"same"}, "a 22-part bin has overlapping pairs"
    again = capture_occlusion_dataset(tmp_path / "again", workcell, CFG)
    assert (again / "labels.jsonl").read_bytes() == (out / "labels.jsonl").read_bytes()
    first = sorted((out / "images").iterdir())[0].name
    assert (again / "images" / first).read_bytes() == (out / "images" / first).read_bytes()
    with pytest.raises(DatasetError, match="another configuration"):
        capture_occlusion_dataset(again, workcell, OcclusionCaptureConfig(n_scenes=1, seed=3))


def test_needs_a_stager(workcell, tmp_path):
    with pytest.raises(ConfigError, match="capturing occlusion pairs"):
        capture_occlusion_dataset(tmp_path / "x", Workcell(workcell.cell), CFG)
