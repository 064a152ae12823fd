"""The command line: help everywhere, one-line errors with exit code ≠ 0 for bad input."""

import subprocess
import sys

import pytest

from binpick.cell.sim.parts import builtin_part_names


def _binpick(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "binpick.cli.main", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


@pytest.mark.parametrize("cmd", [[], ["sim"], ["sim", "pick"], ["sim", "snapshot"], ["bench"], ["bench", "sim"], ["demo"]])
def test_every_command_has_help(cmd):
    r = _binpick(*cmd, "--help")
    assert r.returncode == 0, r.stderr
    assert "Usage" in r.stdout


def test_unknown_part_lists_the_valid_ones(tmp_path):
    r = _binpick("sim", "pick", "--part", "sprocket", "--parts", "2", "--json", str(tmp_path / "o.json"))
    assert r.returncode != 0
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    for name in builtin_part_names():
        assert name in err[0]


def test_unreadable_mesh_gives_a_one_line_error(tmp_path):
    bad = tmp_path / "garbage.stl"
    bad.write_bytes(b"\x00\x01 this is not a mesh" * 10)
    r = _binpick("sim", "pick", "--part", str(bad), "--parts", "2", "--json", str(tmp_path / "o.json"))
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "garbage.stl" in lines[0], r.stderr


def test_non_watertight_mesh_gives_a_one_line_error(tmp_path):
    import trimesh

    box = trimesh.creation.box((0.05, 0.04, 0.03))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)
    path = tmp_path / "open_box.stl"
    open_box.export(path)
    r = _binpick("sim", "pick", "--part", str(path), "--parts", "2", "--json", str(tmp_path / "o.json"))
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "watertight" in lines[0] and "open_box.stl" in lines[0], r.stderr


def test_bad_override_key_lists_valid_keys(tmp_path):
    r = _binpick("sim", "snapshot", "--set", "faults.wobble=1", "--out", str(tmp_path / "s"))
    assert r.returncode != 0
    assert "faults.slip_rate" in r.stderr and len(r.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- hints → this command's flags
def _invoke(*args: str):
    from typer.testing import CliRunner

    from binpick.cli.main import app

    return CliRunner().invoke(app, list(args))


def _error_line(r) -> str:
    lines = [ln for ln in r.output.strip().splitlines() if ln.startswith("error:")]
    assert r.exit_code == 2 and len(lines) == 1, r.output
    return lines[0]


def test_run_maps_a_cell_setting_to_its_cell_option(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    r = _invoke("run", "--cell", "cameras.overhead.depth_fovy_deg=50", "--json", str(tmp_path / "o.json"))
    line = _error_line(r)
    assert "depth_fovy_deg is the separate depth sensor's" in line
    assert line.endswith("; on the command line: --cell cameras.overhead.depth_size_px=512,424"), line
    assert not (tmp_path / "cache").exists()


def test_sim_maps_a_cell_setting_to_set(tmp_path):
    r = _invoke("sim", "snapshot", "--set", "cameras.overhead.depth_fovy_deg=50", "--out", str(tmp_path / "s"))
    line = _error_line(r)
    assert line.endswith("; on the command line: --set cameras.overhead.depth_size_px=512,424"), line
    assert not (tmp_path / "s").exists()


def test_train_maps_a_missing_dataset_to_the_synthesis_command(tmp_path):
    r = _invoke("train", "locator", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "m"), "--no-progress")
    line = _error_line(r)
    assert "synthesise it there from a photo folder" in line
    assert line.endswith(f"; on the command line: binpick synth --photos PHOTOS --out {tmp_path / 'nowhere'}"), line


def test_the_command_line_form_of_each_hint():
    from binpick.cli.common import PART_OPTION, STEP_COMMANDS, command_line_form
    from binpick.errors import STEPS, SettingHint, StepHint

    assert set(STEP_COMMANDS) == set(STEPS)  # every step an error may name has its command
    jaw = SettingHint("tool.kind", "jaw")
    assert command_line_form(jaw, {"cell": "--cell", "recipe": "--set"}, PART_OPTION) == "--cell tool.kind=jaw"
    assert command_line_form(jaw, {"cell": "--set"}, {}) == "--set tool.kind=jaw"
    assert command_line_form(jaw, {"training": "--set"}, {}) is None  # not this command's configuration
    assert command_line_form(SettingHint("parts", "bracket"), {"cell": "--set"}, PART_OPTION) == "--part bracket"
    assert command_line_form(SettingHint("no_distortion", "true", "synthesis"), {},
                             {("synthesis", "no_distortion"): "--no-distortion"}) == "--no-distortion"
    assert command_line_form(SettingHint("input_size", "64,64", "training"), {"training": "--set"}, {}) == \
        "--set input_size=64,64"
    assert command_line_form(StepHint("train", (("kind", "grasp"),)), {}, {}) == \
        "binpick train grasp --data DATASET --out MODEL"
    assert command_line_form(StepHint("calibrate_color_depth", (("camera", "overhead"), ("out", "my cal.json"))),
                             {}, {}) == "binpick calibrate color-depth --camera overhead --out 'my cal.json'"
    assert command_line_form(StepHint("synthesise", (("level", "2"),)), {}, {}) == \
        "binpick synth --photos PHOTOS --out DATASET --level 2"
    assert command_line_form(None, {"cell": "--set"}, {}) is None
