"""binpick bench learning: both arms on the same bins; the learning arm fits a scorer on its log between bins."""

from __future__ import annotations

import json

import numpy as np
import pytest

from binpick.bench.outcome_learning_bench import LearningBenchConfig, markdown_table, run_learning_bench
from binpick.errors import ConfigError
from binpick.pipeline.attempt_log import LOG_FILE
from binpick.wiring.camera_models import CameraModelsConfig


def _earlier_attempts(n: int = 30, failures: int = 6) -> str:
    """Lines of an earlier session's log in the learning arm's folder (its log is appended to)."""
    rng = np.random.default_rng(0)
    lines = []
    for i in range(n):
        share = 0.75 if i < failures else float(rng.uniform(0.9, 1.0))
        lines.append(json.dumps({
            "index": i + 1, "executed": True, "success": i >= failures, "reason": "picked" if i >= failures else "no_seal",
            "candidate": {"score": 0.9, "tilt_deg": 5.0},
            "features": {"ring_share": share, "ring_rms_m": 0.0004, "covered": False, "height_m": 0.03}}))
    return "\n".join(lines) + "\n"


def test_two_bins_per_arm(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    (tmp_path / "logs" / "with").mkdir(parents=True)
    (tmp_path / "logs" / "with" / LOG_FILE).write_text(_earlier_attempts())
    cfg = LearningBenchConfig(bins=2, parts=("cube", "cuboid"), n_parts=3, min_failures=3,
                              cameras=CameraModelsConfig(models="truth"))  # calibration is tested elsewhere
    record = run_learning_bench(cfg, tmp_path / "logs")
    without, with_ = record["arms"]["without"], record["arms"]["with"]
    assert [b["seed"] for b in without["bins"]] == [b["seed"] for b in with_["bins"]]
    assert all(b["scorer"] is None for b in without["bins"]) and without["bins_with_a_scorer"] == 0
    # bin 0 has no scorer in either arm, so it runs the same; bin 1 of the learning arm has one
    assert {k: without["bins"][0][k] for k in ("attempts", "picked")} == \
        {k: with_["bins"][0][k] for k in ("attempts", "picked")}
    fitted = with_["bins"][1]["scorer"]
    assert fitted is not None and fitted["attempts"] >= 30 and fitted["failures"] >= 6
    assert (tmp_path / "logs" / "with" / "scorer_before_bin1.json").exists()
    assert without["success"]["n"] == sum(b["attempts"] for b in without["bins"]) > 0
    lo, hi = without["success"]["wilson95"]
    assert 0.0 <= lo <= without["success"]["rate"] <= hi <= 1.0
    assert "(scorer)" in markdown_table(record)


def test_bad_settings_are_named():
    with pytest.raises(ConfigError, match="bins"):
        LearningBenchConfig(bins=0)
    with pytest.raises(ConfigError):
        LearningBenchConfig(recipe_overrides=("seal.nope=1",))
