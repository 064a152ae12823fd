"""The HOG detector's samples: positives of visible parts, part-free negatives, the loader, refusals."""

import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.detector_captures import (
    DetectorCaptureConfig,
    capture_detector_samples,
    load_detector_samples,
)
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError
from binpick.wiring.sim import pose_cell_config, sim_workcell


def _green(img):
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return int(np.sum((g > r + 40) & (g > b + 40)))


def test_detector_samples_positives_and_part_free_negatives(tmp_path):
    wc = sim_workcell(pose_cell_config(SimCellConfig(), n_parts=6))
    out = capture_detector_samples(tmp_path / "hog", wc, DetectorCaptureConfig(n_scenes=1, n_parts=(6, 6), seed=1))
    samples = load_detector_samples(out)
    pos, neg, frames, boxes = samples.positives, samples.negatives, samples.frames, samples.boxes
    assert pos and all(p.shape == (64, 64, 3) for p in pos)
    assert len(neg) == len(frames) == 1 and neg[0].shape == frames[0].shape == (480, 640, 3)
    assert boxes[0].shape[1] == 4 and len(boxes[0]) >= len(pos)
    assert len(samples.part_boxes[0]) >= len(boxes[0])  # every visible part, partly hidden ones too
    assert samples.scenes[0][0] is frames[0]
    assert _green(frames[0]) > 2000 and _green(neg[0]) == 0  # the parts are taken out, nothing else changes
    assert all(_green(p) > 0.3 * 64 * 64 for p in pos)
    with pytest.raises(ConfigError, match="capturing detector samples"):
        capture_detector_samples(tmp_path / "x", Workcell(wc.cell), DetectorCaptureConfig(n_scenes=1))
    with pytest.raises(DatasetError, match="not a finished"):
        load_detector_samples(tmp_path / "x")
