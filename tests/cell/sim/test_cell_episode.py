"""Episodes: determinism, snapshots on disk, fault injection, a short oracle run."""

import json

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig
from binpick.cell.sim.snapshot import write_snapshot
from binpick.bench.oracle import OracleConfig, run_oracle


def _small(seed: int, **kw) -> SimCellConfig:
    return SimCellConfig(parts=("cube", "cuboid"), n_parts=5, seed=seed, **kw)


def test_same_seed_gives_the_same_scene_json(tmp_path):
    a = write_snapshot(SimCell(_small(11)), tmp_path / "a", cameras=("overhead",))
    b = write_snapshot(SimCell(_small(11)), tmp_path / "b", cameras=("overhead",))
    assert (tmp_path / "a" / "scene.json").read_text() == (tmp_path / "b" / "scene.json").read_text()
    write_snapshot(SimCell(_small(12)), tmp_path / "c", cameras=("overhead",))
    assert (tmp_path / "c" / "scene.json").read_text() != (tmp_path / "a" / "scene.json").read_text()
    assert len(a["parts"]) == len(b["parts"]) == 5


def test_snapshot_layout_and_fields(tmp_path):
    import cv2

    write_snapshot(SimCell(_small(2)), tmp_path)
    scene = json.loads((tmp_path / "scene.json").read_text())
    assert {"id", "name", "T_world_part", "visible_fraction", "occluded_by"} <= set(scene["parts"][0])
    for cam in ("overhead", "wrist_left", "wrist_right", "wrist_center"):
        d = tmp_path / cam
        cam_json = json.loads((d / "camera.json").read_text())
        assert np.asarray(cam_json["K"]).shape == (3, 3) and len(cam_json["dist"]) == 5
        assert np.asarray(cam_json["T_world_camera"]).shape == (4, 4)
        depth = np.load(d / "depth.npy")
        inst = cv2.imread(str(d / "instances.png"), cv2.IMREAD_UNCHANGED)
        rgb = cv2.imread(str(d / "rgb.png"))
        assert depth.dtype == np.float32 and inst.dtype == np.uint16
        assert depth.shape == inst.shape == rgb.shape[:2] == (cam_json["height"], cam_json["width"])
    inst = cv2.imread(str(tmp_path / "overhead" / "instances.png"), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(inst)) - {0} <= {p["id"] for p in scene["parts"]}


def test_corrupt_frames_are_injected_at_the_configured_rate():
    cell = SimCell(_small(1, faults=FaultConfig(corrupt_frame_rate=0.5)))
    flags = [cell.capture("overhead").meta["corrupted"] for _ in range(16)]
    assert 3 <= sum(flags) <= 13


def test_suction_failures_make_the_seal_fail():
    cell = SimCell(_small(4, faults=FaultConfig(suction_failure_rate=1.0)))
    report = run_oracle(cell, cell, OracleConfig(max_attempts=2, max_failures_per_part=1))
    assert report.attempts >= 1 and report.picked == 0
    assert set(report.failure_reasons) == {"no_seal"}


def test_oracle_empties_a_small_bin_without_violations():
    cell = SimCell(_small(5))
    report = run_oracle(cell, cell, OracleConfig())
    assert report.picked >= 4 and report.success_rate >= 0.8
    assert cell.safety_counters()["workspace_violations"] == 0
    assert len(report.records) == report.attempts
    assert all(r.reason == "picked" for r in report.records if r.success)


@pytest.mark.parametrize("bad", [{"n_parts": -1}, {"light": "disco"}, {"parts": ()}])
def test_bad_config_names_the_problem(bad):
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError):
        SimCellConfig(**bad)


def test_slips_drop_parts_during_transport():
    cell = SimCell(_small(6, faults=FaultConfig(slip_rate=1.0)))
    report = run_oracle(cell, cell, OracleConfig(max_attempts=2, max_nudges=0))
    assert report.picked == 0 and report.attempts == 2
    assert set(report.failure_reasons) == {"dropped_in_transport"}


def test_a_bump_shoves_the_bin_contents_mid_run():
    cell = SimCell(_small(7, faults=FaultConfig(bump_every_picks=1)))
    before = {s.id: s.T_world_part[:3, 3].copy() for s in cell.part_states()}
    report = run_oracle(cell, cell, OracleConfig(max_attempts=1))
    assert report.picked == 1
    after = {s.id: s.T_world_part[:3, 3] for s in cell.part_states() if s.status == "in_bin"}
    moved = [np.linalg.norm(after[i] - before[i]) for i in after]
    assert max(moved) > 0.01
