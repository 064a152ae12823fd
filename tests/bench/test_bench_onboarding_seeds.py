"""Benches over several onboardings: reseeding, the spread of every figure, Wilson intervals, resuming."""

from __future__ import annotations

import json
import types
from pathlib import Path

import pytest

from binpick.bench.onboarding_seeds import (
    SEED_STRIDE,
    over_onboardings,
    reseeded,
    spread_table,
    success_intervals,
    wilson_interval,
)
from binpick.bench.pose_hierarchy_bench import PoseHierarchyBenchConfig
from binpick.bench.two_level_bench import TwoLevelBenchConfig
from binpick.bench.unet_watershed_bench import UNetWatershedBenchConfig


def test_every_onboarding_seed_moves_and_the_scenes_stay():
    for cfg in (TwoLevelBenchConfig.quick(), UNetWatershedBenchConfig.quick(), PoseHierarchyBenchConfig.quick()):
        assert reseeded(cfg, 0) is cfg
        moved = reseeded(cfg, 2)
        assert moved.seed == cfg.seed  # the bins it is measured on
        onb = getattr(cfg, "onboarding", None) or cfg.recipe.onboarding
        onb2 = getattr(moved, "onboarding", None) or moved.recipe.onboarding
        seeds = [(p, v) for p, v in _seeds(onb)]
        assert seeds, type(cfg).__name__
        assert [v + 2 * SEED_STRIDE for _p, v in seeds] == [v for _p, v in _seeds(onb2)]
    unet = reseeded(UNetWatershedBenchConfig.quick(), 1)
    assert unet.recipe.onboarding.capture.seed == SEED_STRIDE and unet.test_seed == 1  # held-out bins stay


def _seeds(obj, path=""):
    import dataclasses

    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if f.name == "seed":
            yield f"{path}{f.name}", v
        elif dataclasses.is_dataclass(v):
            yield from _seeds(v, f"{path}{f.name}.")


def test_wilson_interval_on_known_values():
    lo, hi = wilson_interval(95, 100)
    assert lo == pytest.approx(0.8882, abs=1e-4) and hi == pytest.approx(0.9785, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.7225, abs=1e-4)
    assert wilson_interval(0, 0) is None


def test_runs_fold_into_means_spreads_and_pooled_intervals():
    runs = [{"config": {"a": 1}, "success_horizontal": 0.9, "trials_horizontal": 10, "ms": 40.0,
             "picks": {"success_rate": 1.0, "attempts": 20, "records": [1, 2]}, "name": "x"},
            {"config": {"a": 1}, "success_horizontal": 0.7, "trials_horizontal": 10, "ms": 60.0,
             "picks": {"success_rate": 0.9, "attempts": 20, "records": [3]}, "name": "y"}]
    out = over_onboardings(runs, ["r0.json", "r1.json"])
    assert out["ms"] == 50.0 and out["success_horizontal"] == pytest.approx(0.8) and out["name"] == "x"
    assert out["picks"]["records"] == [1, 2]  # lists come from the first run
    over = out["over_onboardings"]
    assert over["runs"] == 2 and over["files"] == ["r0.json", "r1.json"]
    assert over["spread"]["ms"] == {"mean": 50.0, "min": 40.0, "max": 60.0}
    assert over["success"]["success_horizontal"]["successes"] == 16 and over["success"]["success_horizontal"]["n"] == 20
    assert over["success"]["picks.success_rate"]["successes"] == 38
    assert success_intervals(runs)["picks.success_rate"]["wilson95"][1] < 1.0
    table = spread_table(out, {"ms": 30, "success_horizontal": 0.98})
    assert "| ms | 30 | 50 ± 10 | 40 | 60 | – |" in table and "success_horizontal | 0.98 | 0.8 ± 0.1" in table
    assert "picks.success_rate" in table  # a rate the paper does not give is still listed, pooled
    with pytest.raises(ValueError):
        over_onboardings([])


def test_the_cli_runs_each_onboarding_once_and_resumes_the_rest(tmp_path, monkeypatch):
    from binpick.cli import bench_runs as cli_bench

    calls = []

    def run(cfg, _partial):
        calls.append(cfg.recipe.onboarding.capture.seed)
        return {"config": __import__("dataclasses").asdict(cfg), "seconds": 1.0,
                "success_rate": 0.5 + 0.1 * len(calls), "attempts": 10}

    tables = types.SimpleNamespace(
        markdown_tables=lambda r: "table\n",
        write_bench_report=lambda r, d: ((Path(d) / "t.md").write_text("table\n") and None) or (Path(d) / "t.md", Path(d) / "t.html"))
    cfg = UNetWatershedBenchConfig.quick()
    out = tmp_path / "b.json"
    cli_bench.write_bench(out, cfg, 2, {"success_rate": 0.95}, tables, run)
    assert calls == [0, SEED_STRIDE]
    res = json.loads(out.read_text())
    assert res["success_rate"] == pytest.approx(0.65) and res["over_onboardings"]["runs"] == 2
    assert (tmp_path / "b.onboarding1.json").exists() and "Over 2 onboardings" in (tmp_path / "t.md").read_text()
    cli_bench.write_bench(out, cfg, 3, None, tables, run)  # two kept, one more run
    assert calls == [0, SEED_STRIDE, 2 * SEED_STRIDE]
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError):
        cli_bench.write_bench(out, cfg, 0, None, tables, run)
