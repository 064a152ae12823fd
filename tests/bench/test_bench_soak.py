"""The soak: its fault list, how injected faults are matched to what the run detected, and a short soak
end to end (truth camera models, to skip the calibration)."""

import dataclasses

import pytest

from binpick.bench.soak import DEFAULT_FAULTS, FAULT_KINDS, SoakConfig, parse_faults, score_bin
from binpick.cell.sim.config import FaultConfig
from binpick.errors import ConfigError
from binpick.pipeline.record import AttemptRecord, PipelineRun, RunEvent


def rec(i, attempt, reason, t, executed=True):
    return AttemptRecord(i, i, executed, attempt, reason == "picked", reason, "pick", {}, 1, 1.0, 0.1, t_s=t)


def test_parse_faults():
    assert parse_faults("default") == DEFAULT_FAULTS
    assert parse_faults("none") == FaultConfig()
    assert parse_faults("slip_rate=0.1, bump_every_picks=5") == FaultConfig(slip_rate=0.1, bump_every_picks=5)
    with pytest.raises(ConfigError):
        parse_faults("slip_rate=2")
    with pytest.raises(ConfigError):
        parse_faults("slips=0.1")


def test_injected_faults_are_matched_to_what_the_run_detected():
    records = (rec(1, 1, "picked", 10.0), rec(2, 2, "no_seal", 20.0), rec(3, 3, "dropped_in_transport", 30.0),
               rec(4, 4, "protective_stop: stopped", 40.0), rec(5, 5, "picked", 50.0), rec(6, 6, "picked", 60.0))
    events = (RunEvent("look", 1.0), RunEvent("stale_frame", 2.5), RunEvent("look", 11.0),
              RunEvent("capture_failed", 12.0), RunEvent("look", 13.0), RunEvent("look", 21.0),
              RunEvent("look", 31.0), RunEvent("look", 41.0), RunEvent("look", 51.0))
    run = PipelineRun(records, "bin_empty", "", 6, 1, 60.0, 6.0, 0, events, 0.0)
    injected = [{"kind": "corrupt_frame", "t_s": 2.5}, {"kind": "corrupt_frame", "t_s": 3.5},  # one missed
                {"kind": "capture_failure", "t_s": 11.0}, {"kind": "suction_failure", "t_s": 15.0},
                {"kind": "slip", "t_s": 25.0}, {"kind": "protective_stop", "t_s": 35.0},
                {"kind": "bump", "t_s": 49.5}, {"kind": "suction_failure", "t_s": 55.0}]  # the last: not detected
    faults, ruined = score_bin(run, injected)
    got = {k: (c["injected"], c["detected"], c["recovered"]) for k, c in faults.items()}
    assert got == {"corrupt_frame": (2, 1, 1), "capture_failure": (1, 1, 1), "suction_failure": (2, 1, 1),
                   "slip": (1, 1, 1), "protective_stop": (1, 1, 1), "bump": (1, 1, 1)}
    assert ruined == {2, 3, 4, 6}
    assert set(got) == set(FAULT_KINDS)


def test_a_short_soak_end_to_end(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from binpick.bench.soak import run_soak
    from binpick.wiring.camera_models import CameraModelsConfig

    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path))
    cfg = SoakConfig(picks=6, parts=("cube",), n_parts=3, contamination=False, warmup_picks=0,
                     sample_every_picks=2, cameras=CameraModelsConfig(models="truth"),
                     faults=dataclasses.replace(DEFAULT_FAULTS, corrupt_frame_rate=0.3, protective_stop_rate=0.05))
    doc = run_soak(cfg)
    assert doc["picks"] == 6 and doc["crashes"] == 0 and doc["bins"] >= 2  # refilled
    p = doc["parts"]
    assert p["in_tray"] + p["in_bin"] + p["fell_out"] + p["unaccounted"] == p["total"] == 3 * doc["bins"]
    assert p["unaccounted"] == 0
    assert doc["faults"]["corrupt_frame"]["injected"] >= 1
    for c in doc["faults"].values():
        assert c["recovered"] <= c["detected"] <= c["injected"]
    assert doc["fds_start"] > 0 and doc["rss_growth_mb"] is not None and len(doc["samples"]) >= 3
    with pytest.raises(ConfigError, match="picks >= 1"):
        SoakConfig(picks=0)


def test_a_short_soak_through_the_service(tmp_path, monkeypatch):
    """The reference robot client drives serve --sim's twin; protective stops come back as status 7 and are
    recovered with RECOVER; the picks stop at the limit."""
    pytest.importorskip("mujoco")
    from binpick.bench.soak_service import run_service_soak
    from binpick.wiring.camera_models import CameraModelsConfig

    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path))
    cfg = SoakConfig(picks=5, parts=("cube",), n_parts=3, contamination=False, warmup_picks=0,
                     cameras=CameraModelsConfig(models="truth"),
                     faults=dataclasses.replace(FaultConfig(), protective_stop_rate=0.08, corrupt_frame_rate=0.3))
    doc = run_service_soak(cfg)
    assert doc["via"] == "serve" and doc["picks"] == 5 and doc["bins"] >= 1
    p = doc["parts"]
    assert p["in_tray"] + p["in_bin"] + p["fell_out"] + p["unaccounted"] == p["total"] and p["unaccounted"] == 0
    for c in doc["faults"].values():
        assert c["recovered"] <= c["detected"] <= c["injected"]
    assert doc["fds_end"] <= doc["fds_start"] + 2
