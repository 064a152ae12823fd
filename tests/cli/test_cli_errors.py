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
