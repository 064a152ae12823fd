"""Shared CLI plumbing: one-line errors, cell options, progress."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Annotated, Any

import typer
from rich.console import Console

from binpick.errors import BinpickError

console = Console(stderr=True)  # progress and status
results = Console()  # results


def friendly_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn BinpickError (and a missing file) into ``error: …`` on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (BinpickError, FileNotFoundError) as e:
            print(f"error: {e}", file=sys.stderr)
            raise typer.Exit(code=2) from None

    return wrapper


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
    before the ``overrides``, which still win."""
    from binpick.cell.sim.config import SimCellConfig
    from binpick.config_override import apply_overrides

    cfg = SimCellConfig(parts=tuple(part or ("bracket",)), n_parts=parts, light=light, seed=seed,
                        contamination=contamination)
    cfg = prepare(cfg) if prepare else cfg
    return apply_overrides(cfg, list(overrides or []))


def sim_cell_factory(cfg):
    """seed → a fresh SimCell of ``cfg`` with that seed."""
    import dataclasses

    from binpick.cell.sim.cell import SimCell

    return lambda seed: SimCell(dataclasses.replace(cfg, seed=seed))


def oracle_config(cfg):
    """The oracle's settings for cell ``cfg``: parts go to that cell's tray (set with --set bin.tray_center_xy_m)."""
    import dataclasses

    from binpick.bench.oracle import OracleConfig

    oracle = OracleConfig()
    return dataclasses.replace(oracle, pick=dataclasses.replace(oracle.pick, place_xy_m=cfg.bin.tray_center_xy_m))
