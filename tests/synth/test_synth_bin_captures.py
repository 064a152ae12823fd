"""Labelled overhead bin captures (seed 002 §3): crop, classes, depth, determinism, resume."""

import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.errors import DatasetError
from binpick.synth.bin_captures import DEPTH_UNIT_M, BinCaptureConfig, capture_bins
from binpick.synth.bin_roi import Roi, crop_padded
from binpick.synth.border_labels import surface_border_mask
from binpick.training.data import read_index

CELL = SimCellConfig(parts=("cuboid", "octagonal_prism"))
CFG = BinCaptureConfig(n_images=2, n_parts=(3, 5), lights=("strong",), border_px=3, seed=4)


def test_crop_pads_with_zeros_outside_the_image():
    img = np.arange(20, dtype=np.uint8).reshape(4, 5)
    out = crop_padded(img, Roi(-1, 2, 3, 4))
    assert out.shape == (4, 3)
    assert out[0].tolist() == [0, 10, 11] and out[1].tolist() == [0, 15, 16] and not out[2:].any()
    assert Roi(3, 4, 1, 1).to_full(Roi(3, 4, 1, 1).to_crop(np.array([10.0, 20.0]))).tolist() == [10.0, 20.0]


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    return capture_bins(tmp_path_factory.mktemp("bins") / "d", CELL, CFG)


def test_captures_are_a_trainable_dataset_with_consistent_labels(captured):
    index = read_index(captured)
    m = index.manifest
    assert m["complete"] and m["n_object_classes"] == 2 and index.n_classes == 5
    assert m["classes_by_part"] == {"cuboid": 1, "octagonal_prism": 2}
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


def test_same_seed_same_bytes_resume_and_other_config_refused(captured, tmp_path):
    again = capture_bins(tmp_path / "d", CELL, CFG)
    for name in ("images/000001.png", "masks/000001.png", "labels.jsonl"):
        assert (again / name).read_bytes() == (captured / name).read_bytes()
    before = (again / "images/000000.png").stat().st_mtime_ns
    capture_bins(again, CELL, CFG)  # everything is there: nothing is captured again
    assert (again / "images/000000.png").stat().st_mtime_ns == before
    with pytest.raises(DatasetError, match="another configuration"):
        capture_bins(again, CELL, BinCaptureConfig(n_images=2, seed=5))
    assert json.loads((again / "manifest.json").read_text())["n_samples"] == 2
