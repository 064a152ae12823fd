"""Pieces of ``bench two-level`` that need no trained models."""

import numpy as np
import pytest

from binpick.bench.two_level_bench import F1_CONDITIONS, _viewpoint, pixel_f1
from binpick.bench.two_level_tables import markdown_tables


def test_pixel_f1_known_values():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    a[:2] = True  # 8 px
    b[1:3] = True  # 8 px, 4 shared
    assert pixel_f1(a, b) == pytest.approx(2 * 4 / (2 * 4 + 4 + 4))
    assert pixel_f1(a, a) == 1.0
    assert pixel_f1(np.zeros_like(a), np.zeros_like(a)) == 1.0


@pytest.mark.parametrize("cond", sorted(F1_CONDITIONS))
def test_viewpoints_keep_the_part_at_the_same_distance(cond):
    axis, deg, dz = F1_CONDITIONS[cond]
    p = np.array([0.45, 0.02, 0.03])
    T = _viewpoint(p, 0.30 + dz, axis, np.radians(deg))
    assert np.linalg.norm(T[:3, 3] - p) == pytest.approx(0.30 + dz)
    # the tool axis still passes through the part
    along = T[:3, 2] @ (p - T[:3, 3])
    np.testing.assert_allclose(T[:3, 3] + along * T[:3, 2], p, atol=1e-9)


def test_markdown_tables_put_the_paper_beside_ours():
    res = {
        "table1": {v: {c: 0.5 for c in ("low", "strong", "mixed", "mixed+cntm")} for v in "ABCD"},
        "position_error_mm": {"D": {"x": 3.0, "y": 2.0, "n": 10, "by_condition": {"low": {"x": 1.0, "y": 1.5}}}},
        "cfn_position_error_mm": {"D": {"x": 30.0, "y": 20.0, "n": 10}},
        "f1": {"standard": 0.9, "_images": {"standard": 4}},
        "f1_network": {"standard": 0.85},
        "picks": {"attempts": 10, "success_rate": 0.9, "iterations_mean": 2.0, "iterations_max": 4,
                  "first_level_s": 1.0, "s_per_pick": 5.0, "sim_s_per_pick": 9.0},
    }
    from binpick.bench.two_level_bench import PAPER

    md = markdown_tables(res | {"paper": PAPER})
    assert "| low | 50 % / 0 % | 50 % / 0 % | 50 % / 100 % | 50 % / 100 % |" in md
    assert "| D | 3.0 | 2.0 | 30.0 | 20.0 | 10 | x 1.9, y 1.5 |" in md
    assert "| D | 1.0 / 1.5 | – | – | – |" in md
    assert "| standard | 0.900 | 0.850 | 4 |" in md
    assert "Paper-faithful" not in md  # no row without its trials
    cfn = {v: {c: 0.25 for c in ("low", "strong", "mixed", "mixed+cntm")} for v in "ABCD"}
    md = markdown_tables(res | {"paper": PAPER, "table1_cfn_alone": cfn})
    assert "Paper-faithful row, the CFN alone" in md and "| low | 25 % / 0 % | 25 % / 0 % | 25 % / 100 % |" in md
