"""Learning from failures: a logistic outcome model fitted on attempt-log entries."""

from __future__ import annotations

import json

import numpy as np
import pytest

from binpick.errors import DatasetError
from binpick.training.outcome_scorer import (FEATURES, attempt_sample, fit_outcome_scorer, load_outcome_scorer,
                                             save_outcome_scorer)


def _entry(rng, ring_share: float, success: bool, executed: bool = True) -> dict:
    return {"executed": executed, "success": success,
            "candidate": {"score": float(rng.uniform(0.8, 1.0)), "tilt_deg": float(rng.uniform(0, 30))},
            "features": {"ring_share": ring_share, "ring_rms_m": float(rng.uniform(0, 0.001)), "covered": False,
                         "height_m": float(rng.uniform(0.01, 0.06)), "segment": 3}}


def _log(n: int = 200, seed: int = 0) -> list[dict]:
    """Sites whose lip ring is less than 85 % complete fail four times in five; the others one in fifty."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        share = float(rng.uniform(0.7, 1.0))
        out.append(_entry(rng, share, bool(rng.random() > (0.8 if share < 0.85 else 0.02))))
    return out


def test_the_fitted_model_finds_what_makes_picks_fail():
    scorer = fit_outcome_scorer(_log())
    assert scorer is not None and scorer.n_attempts == 200 and scorer.features == FEATURES
    base = {"score": 0.9, "tilt_deg": 10.0, "ring_rms_m": 0.0005, "covered": 0.0, "height_m": 0.03}
    assert scorer.probability({**base, "ring_share": 0.75}) < 0.5 < scorer.probability({**base, "ring_share": 0.98})
    assert scorer.weights[FEATURES.index("ring_share")] > 2 * max(abs(w) for f, w in zip(FEATURES, scorer.weights)
                                                                   if f != "ring_share")
    assert fit_outcome_scorer(_log()) == scorer  # deterministic


def test_too_few_outcomes_of_either_kind_fit_nothing():
    rng = np.random.default_rng(1)
    assert fit_outcome_scorer([_entry(rng, 0.9, True) for _ in range(50)] + [_entry(rng, 0.7, False)] * 2) is None
    assert fit_outcome_scorer([_entry(rng, 0.7, False) for _ in range(5)]) is None
    with pytest.raises(ValueError, match="min_failures"):
        fit_outcome_scorer(_log(), min_failures=0)


def test_samples_need_a_run_pick_and_every_measure():
    rng = np.random.default_rng(2)
    x, ok = attempt_sample(_entry(rng, 0.9, True))
    assert len(x) == len(FEATURES) and ok is True and x[FEATURES.index("covered")] == 0.0
    assert attempt_sample(_entry(rng, 0.9, True, executed=False)) is None
    missing = _entry(rng, 0.9, True)
    del missing["features"]["ring_rms_m"]
    assert attempt_sample(missing) is None


def test_save_load_round_trip_and_bad_files(tmp_path):
    scorer = fit_outcome_scorer(_log())
    path = save_outcome_scorer(scorer, tmp_path / "s.json")
    assert load_outcome_scorer(path) == scorer
    with pytest.raises(DatasetError, match="does not exist"):
        load_outcome_scorer(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(DatasetError, match="unreadable"):
        load_outcome_scorer(tmp_path / "bad.json")
    info = json.loads(path.read_text())
    (tmp_path / "other.json").write_text(json.dumps({**info, "format": "something-else"}))
    with pytest.raises(DatasetError, match="not a binpick outcome scorer"):
        load_outcome_scorer(tmp_path / "other.json")
    (tmp_path / "short.json").write_text(json.dumps({**info, "weights": info["weights"][:2]}))
    with pytest.raises(DatasetError, match="weights"):
        load_outcome_scorer(tmp_path / "short.json")
