"""`binpick run`: bad input fails with one line before any work."""

from typer.testing import CliRunner

from binpick.cli.main import app


def test_unknown_recipe_lists_the_valid_ones(tmp_path):
    r = CliRunner().invoke(app, ["run", "--recipe", "nope", "--json", str(tmp_path / "o.json")])
    assert r.exit_code == 2
    assert ("valid recipes: binpick, binpick-jaw, pose-hierarchy, selfsup-grasp, two-level, unet-watershed, "
            "watershed-stereo") in r.output


def test_unknown_recipe_setting_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    r = CliRunner().invoke(app, ["run", "--set", "controller.nope=1", "--json", str(tmp_path / "o.json")])
    assert r.exit_code == 2
    assert "nope" in r.output
    assert not (tmp_path / "cache").exists()  # nothing was onboarded


def test_run_with_a_cell_file_reports_its_camera_models(tmp_path, monkeypatch):
    """A cell.yaml names the overhead camera's calibration files (here the simulator's own model, its focal
    length 1 % off, as a miscalibration would be); the run's cell reports them and the run goes on."""
    import dataclasses
    import json

    import pytest

    pytest.importorskip("mujoco")
    from binpick.cell.camera_files import write_intrinsics, write_pose
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig

    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    cell = SimCell(SimCellConfig(n_parts=0))
    try:
        cam = cell.describe().camera("overhead")
    finally:
        cell.rig.close()
    off = dataclasses.replace(cam.intrinsics, fx=cam.intrinsics.fx * 1.01, fy=cam.intrinsics.fy * 1.01)
    write_intrinsics(tmp_path / "overhead.yaml", off)
    write_pose(tmp_path / "overhead.pose.yaml", "T_base_camera", cam.T_mount_camera)
    (tmp_path / "cell.yaml").write_text(
        "cameras:\n  overhead: {driver: sim, intrinsics: overhead.yaml, pose: overhead.pose.yaml, mount: fixed}\n"
        "tool: {kind: suction}\nparts: [cuboid]\n")
    out = tmp_path / "run.json"
    r = CliRunner().invoke(app, ["run", "--recipe", "binpick", "--cell", str(tmp_path / "cell.yaml"), "--parts", "2",
                                 "--set", "loop.max_attempts=1", "--attempt-log", str(tmp_path / "log"),
                                 "--json", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    from binpick.pipeline.attempt_log import read_attempt_log

    logged = read_attempt_log(tmp_path / "log").entries
    assert doc["attempt_log"] == str(tmp_path / "log")
    assert len(logged) == sum(len(e["records"]) for e in doc["episodes"]) >= 1
    assert {e["run"] for e in logged} == {"binpick_seed0"}
    assert doc["config"]["cell"]["calibration"] == str((tmp_path / "cell.yaml").resolve())
    assert doc["config"]["cell"]["parts"] == ["cuboid"] and doc["attempts"] <= 1
