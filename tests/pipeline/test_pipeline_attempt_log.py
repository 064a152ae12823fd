"""The attempt log: each record of a real run with its crops, candidate and outcome, read back whole."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.errors import DatasetError
from binpick.pipeline.attempt_log import LOG_FILE, AttemptLog, crop_around, read_attempt_log
from binpick.pipeline.loop import run_pipeline
from binpick.recipes.registry import get_recipe
from binpick.wiring.sim import sim_workcell

PARTS = ("cube", "octagonal_prism")


def test_crop_around_pads_outside_the_image_and_refuses_points_off_it():
    image = np.arange(6 * 8, dtype=np.uint8).reshape(6, 8)
    crop, box = crop_around(image, np.array([1.2, 0.7]), 4)
    assert box == [-1, -2, 3, 2] and crop.shape == (4, 4)
    np.testing.assert_array_equal(crop[2:, 1:], image[0:2, 0:3])
    assert not crop[:2].any() and not crop[:, 0].any()
    rgb = np.ones((6, 8, 3), np.uint8)
    assert crop_around(rgb, np.array([4.0, 3.0]), 4)[0].shape == (4, 4, 3)
    for uv in ([8.0, 1.0], [-0.1, 1.0], [np.nan, 1.0]):
        assert crop_around(image, np.array(uv), 4) is None


def test_a_run_logs_every_record_with_its_crops(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    entry = get_recipe("binpick")
    cfg = entry.config()
    models = entry.onboard(sim_workcell(SimCellConfig(parts=PARTS)), cfg, PARTS, lambda _m: None)
    cell = SimCell(SimCellConfig(parts=PARTS, n_parts=3, seed=2))
    log = AttemptLog(tmp_path / "log", "bin2", crop_px=64)
    run = run_pipeline(cell, entry.build(cell, models, cfg), [log])
    assert run.records and log.lines == len(run.records)

    contents = read_attempt_log(tmp_path / "log")
    assert contents.skipped_lines == 0 and len(contents.entries) == len(run.records)
    for entry_, record in zip(contents.entries, run.records):
        assert entry_["run"] == "bin2" and entry_["index"] == record.index
        assert entry_["success"] == record.success and entry_["reason"] == record.reason
        assert entry_["candidate"]["point_base_m"] == list(record.candidate["point_base_m"])
        assert "scores" not in entry_  # nothing scored from ground truth is kept
        assert {"ring_share", "ring_rms_m", "covered", "height_m"} <= set(entry_["features"])
        rgb = cv2.imread(str(tmp_path / "log" / entry_["rgb_crop"]), cv2.IMREAD_UNCHANGED)
        depth = cv2.imread(str(tmp_path / "log" / entry_["depth_crop"]), cv2.IMREAD_UNCHANGED)
        assert rgb.shape == (64, 64, 3) and depth.shape == (64, 64) and depth.dtype == np.uint16
        # the candidate's point is at the crop's centre: its depth there is the point's, within the noise
        z_m = depth[28:36, 28:36].astype(float) / 1000.0
        x0, y0 = entry_["crop_box_px"][:2]
        assert x0 <= entry_["uv_px"][0] < x0 + 64 and y0 <= entry_["uv_px"][1] < y0 + 64
        assert np.median(z_m[z_m > 0]) == pytest.approx(_depth_of(cell, record), abs=0.02)


def _depth_of(cell, record) -> float:
    T = np.linalg.inv(cell.capture("overhead").T_base_camera)
    p = np.asarray(record.candidate["point_base_m"], float)
    return float((T[:3, :3] @ p + T[:3, 3])[2])


def test_a_torn_last_line_is_skipped_and_counted(tmp_path):
    good = {"index": 1, "success": True, "candidate": {}, "reason": "picked"}
    (tmp_path / LOG_FILE).write_text(json.dumps(good) + "\n" + json.dumps([1, 2]) + "\n" + '{"index": 2, "succ')
    contents = read_attempt_log(tmp_path)
    assert [e["index"] for e in contents.entries] == [1] and contents.skipped_lines == 2
    with pytest.raises(DatasetError, match="attempt log"):
        read_attempt_log(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="run_id"):
        AttemptLog(tmp_path, "a/b")
