"""Instance matching and the F1 score of eq (1)."""

import numpy as np
import pytest

from binpick.errors import ConfigError, ImageError
from binpick.perception.instance_f1 import f1_score, match_instances, mean_f1


def _squares(n: int, shift: int = 0, side: int = 10) -> np.ndarray:
    m = np.zeros((40, 20 * n + 20), np.int32)
    for i in range(n):
        m[10:10 + side, 20 * i + 5 + shift:20 * i + 5 + shift + side] = i + 1
    return m


def test_paper_table_2() -> None:
    assert f1_score(8, 0, 2) == pytest.approx(16 / 18) == pytest.approx(0.8889, abs=1e-4)
    assert f1_score(11, 0, 0) == 1.0
    assert f1_score(9, 0, 2) == pytest.approx(0.9)
    assert f1_score(10, 0, 1) == pytest.approx(0.9524, abs=1e-4)
    rows = [(8, 0, 2), (11, 0, 0), (10, 0, 0), (9, 0, 2), (11, 0, 0), (10, 0, 1)]
    assert mean_f1(rows) == pytest.approx(0.957, abs=1e-3)  # the paper truncates to 0.95
    assert f1_score(0, 0, 0) == 1.0
    with pytest.raises(ConfigError):
        f1_score(-1, 0, 0)
    with pytest.raises(ConfigError):
        mean_f1([])


def test_perfect_missing_and_extra() -> None:
    gt = _squares(3)
    assert match_instances(gt, gt) == (3, 0, 0)
    pred = np.where(gt == 3, 0, gt * 7)  # other ids, one instance missed
    assert match_instances(pred, gt) == (2, 0, 1)
    pred[30:38, 2:10] = 9  # an extra detection
    assert match_instances(pred, gt) == (2, 1, 1)
    assert match_instances(np.zeros_like(gt), np.zeros_like(gt)) == (0, 0, 0)


def test_shift_below_iou_threshold() -> None:
    gt = _squares(1)
    assert match_instances(_squares(1, shift=2), gt) == (1, 0, 0)  # IoU 80/120 = 0.67
    assert match_instances(_squares(1, shift=5), gt) == (0, 1, 1)  # IoU 50/150 = 0.33
    assert match_instances(_squares(1, shift=5), gt, iou_min=0.3) == (1, 0, 0)


def test_one_to_one() -> None:
    gt = _squares(1, side=10)
    pred = np.zeros_like(gt)
    pred[10:20, 5:10] = 1  # two halves of one GT: IoU 0.5 each, only one may match
    pred[10:20, 10:15] = 2
    assert match_instances(pred, gt, iou_min=0.5) == (1, 1, 0)


def test_ignored_ground_truth() -> None:
    gt = _squares(3)
    pred = gt.copy()
    assert match_instances(pred, gt, gt_ignore={2}) == (2, 0, 0)  # matches the ignored one: neither
    pred[pred == 2] = 0
    assert match_instances(pred, gt, gt_ignore={2}) == (2, 0, 0)  # missing it: no FN
    pred[12:16, 27:31] = 5  # a small piece mostly inside ignored GT 2 (IoU 0.16)
    assert match_instances(pred, gt, gt_ignore={2}) == (2, 0, 0)
    assert match_instances(pred, gt) == (2, 1, 1)


def test_bad_inputs() -> None:
    with pytest.raises(ImageError):
        match_instances(np.zeros((4, 4), np.int32), np.zeros((4, 5), np.int32))
    with pytest.raises(ImageError):
        match_instances(np.zeros((4, 4), np.float32), np.zeros((4, 4), np.int32))
    with pytest.raises(ConfigError):
        match_instances(np.zeros((4, 4), np.int32), np.zeros((4, 4), np.int32), iou_min=0.0)
