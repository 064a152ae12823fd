"""The one candidate value every stage passes on."""

import numpy as np
import pytest

from binpick.pipeline.candidate import Candidate, tilt_deg


def test_suction_candidate_approaches_against_the_normal_and_normalises():
    c = Candidate.suction(np.array([0.4, 0.0, 0.05]), np.array([0.0, 0.0, 2.0]), "s", class_name="cuboid")
    assert np.allclose(c.approach_base, [0, 0, -1]) and np.allclose(c.normal_base, [0, 0, 1])
    assert tilt_deg(c) == pytest.approx(0.0)
    leaning = Candidate.suction(np.zeros(3), np.array([0.0, np.sin(0.3), np.cos(0.3)]), "s")
    assert tilt_deg(leaning) == pytest.approx(np.degrees(0.3))


def test_but_records_the_stage_and_merges_extras():
    c = Candidate.suction(np.zeros(3), None, "a", extras={"one": 1})
    d = c.but("b", point_base_m=np.ones(3), extras={"two": 2})
    assert d.stage == "b" and d.extras == {"one": 1, "two": 2} and np.allclose(d.point_base_m, 1)
    assert c.stage == "a" and c.extras == {"one": 1}
    s = d.summary()
    assert s["stage"] == "b" and s["tool_kind"] == "suction" and s["point_base_m"] == [1.0, 1.0, 1.0]


def test_bad_geometry_is_refused():
    with pytest.raises(ValueError, match="non-zero approach"):
        Candidate(np.zeros(3), np.zeros(3), "suction", "x")
    with pytest.raises(ValueError):
        Candidate(np.array([np.nan, 0, 0]), np.array([0, 0, -1.0]), "suction", "x")
