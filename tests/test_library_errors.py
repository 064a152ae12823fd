"""Library errors speak in library words: no CLI flags or commands in their messages; fixes travel as hints."""

import ast
import pickle
import re
from pathlib import Path

import pytest

from binpick.errors import (
    SCOPES,
    STEPS,
    BinpickError,
    CalibrationError,
    ConfigError,
    DatasetError,
    SettingHint,
    StepHint,
    UnknownNameError,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "binpick"
CLI_FLAG = re.compile(r"--[a-z]")
CLI_COMMAND = re.compile(r"\bbinpick (photos|synth|train|calibrate|bins|run|sim|demo|bench|export)\b")


def _strings(node: ast.AST) -> list[ast.Constant]:
    return [n for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def _raise_strings(tree: ast.Module) -> list[ast.Constant]:
    """String constants inside ``raise`` expressions, and those of the module's assignments and functions
    that a raise reads by name (``_FIX``, ``fix``) or calls (``_fix(...)``)."""
    assigned: dict[str, list[ast.AST]] = {}
    functions: dict[str, ast.AST] = {}
    for n in ast.walk(tree):
        if isinstance(n, ast.Assign):
            for t in n.targets:
                for name in ast.walk(t):
                    if isinstance(name, ast.Name):
                        assigned.setdefault(name.id, []).append(n.value)
        elif isinstance(n, ast.FunctionDef):
            functions[n.name] = n
    out = []
    for r in (n for n in ast.walk(tree) if isinstance(n, ast.Raise) and n.exc is not None):
        out += _strings(r.exc)
        for n in ast.walk(r.exc):
            if isinstance(n, ast.Name):
                for value in assigned.get(n.id, []):
                    out += _strings(value)
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in functions:
                for ret in (m for m in ast.walk(functions[n.func.id]) if isinstance(m, ast.Return) and m.value):
                    out += _strings(ret.value)
    return out


def test_no_library_error_message_names_a_cli_flag_or_command():
    found = []
    for path in sorted(SRC.rglob("*.py")):
        if "cli" in path.relative_to(SRC).parts:
            continue
        for s in _raise_strings(ast.parse(path.read_text(), str(path))):
            if CLI_FLAG.search(s.value) or CLI_COMMAND.search(s.value):
                found.append(f"{path.relative_to(SRC.parent)}:{s.lineno}: {s.value!r}")
    assert not found, "library errors name CLI flags or commands (give them a hint instead):\n" + "\n".join(found)


def test_the_scan_sees_flags_in_raises_and_in_the_fixes_they_read():
    tree = ast.parse('_FIX = "use --set a=1"\n'
                     'def _fix(p):\n    return f"run `binpick synth --out {p}`"\n'
                     'def f():\n    raise ValueError(f"bad --part {1}")\n'
                     'def g():\n    raise ValueError(_FIX)\n'
                     'def h(p):\n    raise ValueError(_fix(p))\n')
    hits = [s.value for s in _raise_strings(tree) if CLI_FLAG.search(s.value)]
    assert any("--part" in h for h in hits) and "use --set a=1" in hits and any("--out" in h for h in hits)


def test_a_setting_hint_and_a_step_hint():
    e = ConfigError("configure the jaw gripper (tool.kind=jaw)", setting=("tool.kind", "jaw"))
    assert e.hint == SettingHint("tool.kind", "jaw", "cell") and str(e) == "configure the jaw gripper (tool.kind=jaw)"
    e = ConfigError("make it square (input_size=64,64)", setting=("input_size", "64,64"), scope="training")
    assert e.hint == SettingHint("input_size", "64,64", "training")
    e = DatasetError("synthesise it", step="synthesise", inputs={"out": Path("/d"), "level": 2})
    assert e.hint == StepHint("synthesise", (("out", "/d"), ("level", "2")))
    assert BinpickError("plain").hint is None and UnknownNameError("part", "x", ["a"]).hint is None
    with pytest.raises(AttributeError):
        e.hint.step = "train"  # frozen


def test_a_hint_survives_pickling_and_bad_hints_are_refused():
    e = pickle.loads(pickle.dumps(CalibrationError("again", step="calibrate_camera", inputs={"out": "c.yaml"})))
    assert str(e) == "again" and e.hint == StepHint("calibrate_camera", (("out", "c.yaml"),))
    with pytest.raises(TypeError):
        ConfigError("x", setting=("a", "1"), scope="nowhere")
    with pytest.raises(TypeError):
        ConfigError("x", step="dance")
    with pytest.raises(TypeError):
        ConfigError("x", setting=("a", "1"), step="train")
    assert "cell" in SCOPES and "synthesise" in STEPS


def test_cell_setting_errors_name_the_field_not_a_flag():
    from binpick.cell.sim.config import CameraConfig, SimCellConfig

    with pytest.raises(ConfigError) as e:
        CameraConfig("overhead", has_depth=True, depth_fovy_deg=40.0)
    assert "cameras.overhead.depth_size_px=512,424" in str(e.value) and not CLI_FLAG.search(str(e.value))
    assert e.value.hint == SettingHint("cameras.overhead.depth_size_px", "512,424", "cell")
    with pytest.raises(ConfigError) as e:
        SimCellConfig(parts=())
    assert not CLI_FLAG.search(str(e.value)) and e.value.hint == SettingHint("parts", "bracket", "cell")
