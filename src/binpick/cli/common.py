"""Shared CLI plumbing: one-line errors, cell options, progress."""

from __future__ import annotations

import functools
import os
import shlex
import sys
from collections.abc import Callable, Mapping
from typing import Annotated, Any

import typer
from rich.console import Console

from binpick.errors import SCOPES, BinpickError, Hint, SettingHint, StepHint

console = Console(stderr=True)  # progress and status
results = Console()  # results

#: The command that performs each step of an error's :class:`~binpick.errors.StepHint`, and how it takes
#: the step's inputs: ``(input, option, placeholder)``, the option ``""`` for a positional argument, the
#: placeholder shown when the error does not give that input (None: left out).
STEP_COMMANDS: dict[str, tuple[str, tuple[tuple[str, str, str | None], ...]]] = {
    "photograph": ("binpick photos", (("out", "--out", "PHOTOS"),)),
    "calibrate_camera": ("binpick calibrate camera", (("images", "--images", "PHOTOS"),
                                                     ("out", "--out", "CAMERA.yaml"))),
    "calibrate_color_depth": ("binpick calibrate color-depth", (("camera", "--camera", None),
                                                                 ("out", "--out", "FILE"))),
    "synthesise": ("binpick synth", (("photos", "--photos", "PHOTOS"), ("out", "--out", "DATASET"),
                                     ("level", "--level", None))),
    "capture_bins": ("binpick bins capture", (("out", "--out", "DATASET"),)),
    "train": ("binpick train", (("kind", "", "KIND"), ("data", "--data", "DATASET"), ("out", "--out", "MODEL"))),
}

#: ``--part`` sets the cell's ``parts`` (for the commands whose ``--part`` is the cell's).
PART_OPTION: Mapping[tuple[str, str], str] = {("cell", "parts"): "--part"}


def command_line_form(hint: Hint | None, scopes: Mapping[str, str],
                      options: Mapping[tuple[str, str], str]) -> str | None:
    """How a user of this command makes the fix ``hint`` names, or None when the command cannot.

    ``scopes``: per configuration scope, the option that takes its ``key=value`` (``{"cell": "--cell"}``);
    ``options``: per ``(scope, key)``, an option of the command's own that sets that field (``--part``;
    a flag alone for the value ``true``). A step is the command that performs it, with the error's inputs.
    """
    if isinstance(hint, SettingHint):
        flag = options.get((hint.scope, hint.key))
        if flag is not None:
            return flag if hint.value.lower() == "true" else f"{flag} {shlex.quote(hint.value)}"
        if hint.scope in scopes:
            return f"{scopes[hint.scope]} {shlex.quote(f'{hint.key}={hint.value}')}"
        return None
    if isinstance(hint, StepHint):
        command, params = STEP_COMMANDS[hint.step]
        given = dict(hint.inputs)
        words = [command]
        for name, flag, placeholder in params:
            value = given.get(name, placeholder)
            if value is not None:
                words += [shlex.quote(value)] if flag == "" else [flag, shlex.quote(value)]
        return " ".join(words)
    return None


def friendly_errors(fn: Callable[..., Any] | None = None, /, *,
                    options: Mapping[tuple[str, str], str] | None = None, **scopes: str) -> Any:
    """Turn BinpickError (and a missing file) into one ``error: …`` line on stderr and exit code 2.

    When the error carries a hint (:attr:`binpick.errors.BinpickError.hint`), the line ends with how to
    make the fix with this command: ``; on the command line: --cell tool.kind=jaw``. Each command declares
    which of its options takes which configuration's ``key=value`` (``scopes``: ``cell="--cell",
    recipe="--set"``; a scope it does not name gets no command-line form) and which config fields it takes
    as options of their own (``options``, e.g. :data:`PART_OPTION`). Bare ``@friendly_errors`` maps no
    setting; a step always maps to the command that performs it (:data:`STEP_COMMANDS`).
    """
    unknown = sorted(set(scopes) - set(SCOPES))
    if unknown:
        raise TypeError(f"unknown setting scopes {unknown}; valid: {', '.join(SCOPES)}")
    own = dict(options or {})

    def decorate(f: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(f)
        def wrapper(*args, **kwargs):
            try:
                return f(*args, **kwargs)
            except (BinpickError, FileNotFoundError) as e:
                form = command_line_form(getattr(e, "hint", None), scopes, own)
                print(f"error: {e}" + (f"; on the command line: {form}" if form else ""), file=sys.stderr)
                raise typer.Exit(code=2) from None

        return wrapper

    return decorate(fn) if fn is not None else decorate


def percent(rate: float | None) -> str:
    return "no attempts" if rate is None else f"{100 * rate:.1f} %"


def ensure_offscreen_gl() -> None:
    """MuJoCo renders offscreen through EGL unless the user chose otherwise."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


PartsOpt = Annotated[int, typer.Option("--parts", help="Number of parts dropped into the bin.")]
PartOpt = Annotated[
    list[str] | None,
    typer.Option("--part", help="Part type: a built-in name or an STL/OBJ path; repeat for a mixture."),
]
LightOpt = Annotated[str, typer.Option("--light", help="Light preset: strong, weak or mixed.")]
SeedOpt = Annotated[int, typer.Option("--seed", help="Random seed: same seed, same scene.")]
ContaminationOpt = Annotated[
    bool, typer.Option("--contamination/--no-contamination", help="Add interferents and stains to the bin.")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override any cell config field, e.g. --set faults.slip_rate=0.05."),
]


def cell_config(parts: int, part: list[str] | None, light: str, seed: int, contamination: bool,
                overrides: list[str] | None, prepare=None):
    """The SimCellConfig the common options describe; ``prepare`` (a recipe's, e.g. its tool) is applied
    before the ``overrides``, which still win. An override that names a ``cell.yaml`` applies that file
    (its parts unless ``--part`` is given, its tool, its cameras' calibration) before the ``key=value`` ones."""
    from binpick.cell.sim.config import SimCellConfig
    from binpick.config_override import apply_overrides
    from binpick.wiring.cell_yaml import apply_cell_file, is_cell_file

    cfg = SimCellConfig(parts=tuple(part or ("bracket",)), n_parts=parts, light=light, seed=seed,
                        contamination=contamination)
    for path in (o for o in overrides or [] if is_cell_file(o)):
        cfg = apply_cell_file(cfg, path, parts_given=bool(part))
    cfg = prepare(cfg) if prepare else cfg
    return apply_overrides(cfg, [o for o in overrides or [] if not is_cell_file(o)])


def camera_models_config(overrides: list[str] | None):
    """``(CameraModelsConfig, the other overrides)``: the ``cameras.*`` settings of ``--set`` (e.g.
    ``cameras.models=truth``) taken out of a recipe's overrides."""
    from binpick.config_override import apply_overrides
    from binpick.wiring.camera_models import CameraModelsConfig

    mine = [o.split(".", 1)[1] for o in overrides or [] if o.startswith("cameras.")]
    return apply_overrides(CameraModelsConfig(), mine), [o for o in overrides or [] if not o.startswith("cameras.")]


def sim_cell_factory(cfg):
    """seed → a fresh SimCell of ``cfg`` with that seed."""
    import dataclasses

    from binpick.cell.sim.cell import SimCell

    return lambda seed: SimCell(dataclasses.replace(cfg, seed=seed))


def oracle_config(cfg):
    """The oracle's settings for cell ``cfg``: parts go to that cell's tray (the cell's ``bin.tray_center_xy_m``)."""
    import dataclasses

    from binpick.bench.oracle import OracleConfig

    oracle = OracleConfig()
    return dataclasses.replace(oracle, pick=dataclasses.replace(oracle.pick, place_xy_m=cfg.bin.tray_center_xy_m))
