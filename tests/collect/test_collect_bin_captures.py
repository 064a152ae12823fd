"""Overhead bin captures (seed 002 §3): labelled in a staged cell, unlabelled on a cell alone."""

import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.bin_captures import (
    DEPTH_UNIT_M,
    BinCaptureConfig,
    capture_bins,
    capture_roi,
    part_classes,
)
from binpick.collect.workcell import Workcell
from binpick.errors import DatasetError, UnknownNameError
from binpick.synth.border_labels import surface_border_mask
from binpick.training.data import read_index
from binpick.wiring.sim import sim_workcell

CELL = SimCellConfig(parts=("cuboid", "octagonal_prism"))
CFG = BinCaptureConfig(n_images=2, n_parts=(3, 5), lights=("strong",), border_px=3, seed=4)


@pytest.fixture(scope="module")
def workcell():
    return sim_workcell(CELL)


@pytest.fixture(scope="module")
def captured(tmp_path_factory, workcell):
    return capture_bins(tmp_path_factory.mktemp("bins") / "d", workcell, CFG)


def test_captures_are_a_trainable_dataset_with_consistent_labels(captured, workcell):
    index = read_index(captured)
    m = index.manifest
    assert m["complete"] and m["n_object_classes"] == 2 and index.n_classes == 5
    assert m["classes_by_part"] == part_classes(workcell.labels) == {"cuboid": 1, "octagonal_prism": 2}
    assert m["cell"] == json.loads(json.dumps(CELL.to_dict()))
    for label in index.labels:
        ids = cv2.imread(str(captured / label["instances"]), cv2.IMREAD_UNCHANGED).astype(np.int32)
        mask = cv2.imread(str(captured / label["mask"]), cv2.IMREAD_UNCHANGED)
        rgb = cv2.imread(str(captured / label["file"]))
        assert rgb.shape[:2] == mask.shape == ids.shape and mask.shape[0] % 32 == 0 and mask.shape[1] % 32 == 0
        classes = {int(k): v for k, v in label["instance_class"].items()}
        assert set(classes) == set(np.unique(ids[ids > 0]).tolist()) and set(classes.values()) <= {1, 2}
        np.testing.assert_array_equal(mask, surface_border_mask(ids, classes, 2, 3))
        depth_m = cv2.imread(str(captured / label["depth"]), cv2.IMREAD_UNCHANGED) * DEPTH_UNIT_M
        floor = depth_m[ids == 0]
        # the overhead camera is about 1 m above the floor; parts are nearer
        assert 0.8 < np.median(floor[floor > 0]) < 1.1 and np.median(depth_m[ids > 0]) < np.median(floor[floor > 0])
        assert 3 <= label["n_parts"] <= 5 and label["light"] == "strong"


def test_same_seed_same_bytes_resume_and_other_config_refused(captured, workcell, tmp_path):
    again = capture_bins(tmp_path / "d", workcell, CFG)
    for name in ("images/000001.png", "masks/000001.png", "labels.jsonl", "manifest.json"):
        assert (again / name).read_bytes() == (captured / name).read_bytes()
    before = (again / "images/000000.png").stat().st_mtime_ns
    capture_bins(again, workcell, CFG)  # everything is there: nothing is captured again
    assert (again / "images/000000.png").stat().st_mtime_ns == before
    with pytest.raises(DatasetError, match="another configuration"):
        capture_bins(again, workcell, BinCaptureConfig(n_images=2, seed=5))
    with pytest.raises(UnknownNameError, match="light preset"):
        capture_bins(tmp_path / "e", workcell, BinCaptureConfig(n_images=1, lights=("dim",)))


def test_a_cell_alone_gives_the_same_crops_unlabelled(workcell, tmp_path):
    """No stager, no labels (a real cell): the bin as it is, cropped the same way, written for annotation."""
    workcell.stager.new_bin(77, 4)
    stirred = []
    out = capture_bins(tmp_path / "real", Workcell(workcell.cell), BinCaptureConfig(n_images=2, seed=1),
                       next_bin=stirred.append)
    assert stirred == [0, 1]
    m = json.loads((out / "manifest.json").read_text())
    assert m["complete"] and not m["labelled"] and "binpick bins import" in m["needs_annotations"]
    assert m["cell"] == json.loads(json.dumps(workcell.cell.describe().identity())) and m["n_samples"] == 2
    assert not (out / "labels.jsonl").exists() and not (out / "masks").exists()
    with pytest.raises(DatasetError):
        read_index(out)  # nothing to train on before the annotations are imported
    shot = json.loads((out / "captures" / "000001.json").read_text())
    frame = workcell.cell.capture("overhead")
    roi = capture_roi(workcell.cell.describe().bin, frame)
    assert shot["roi_xywh"] == [roi.x, roi.y, roi.w, roi.h] and shot["seed"] is None
    rgb = cv2.imread(str(out / shot["file"]))
    depth = cv2.imread(str(out / shot["depth"]), cv2.IMREAD_UNCHANGED)
    assert rgb.shape[:2] == depth.shape == (roi.h, roi.w) and depth.dtype == np.uint16
    assert len((out / "captures.jsonl").read_text().splitlines()) == 2
