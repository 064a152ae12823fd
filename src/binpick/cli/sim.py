"""``binpick sim …``: drive the simulated cell directly."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import (
    PART_OPTION,
    ContaminationOpt,
    LightOpt,
    PartOpt,
    PartsOpt,
    SeedOpt,
    SetOpt,
    cell_config,
    console,
    ensure_offscreen_gl,
    results,
    friendly_errors,
    percent,
)
from binpick.errors import UnknownNameError

sim_app = typer.Typer(help="Run the simulated cell: pick with a policy, write snapshots.", no_args_is_help=True)

POLICIES = ("oracle",)


@sim_app.command("pick")
@friendly_errors(cell="--set", options=PART_OPTION)
def pick(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the run's JSON report.")],
    policy: Annotated[str, typer.Option("--policy", help="Picking policy: oracle.")] = "oracle",
    parts: PartsOpt = 20,
    part: PartOpt = None,
    light: LightOpt = "strong",
    seed: SeedOpt = 0,
    episodes: Annotated[int, typer.Option("--episodes", help="Bins to empty, seeds S, S+1, …")] = 1,
    contamination: ContaminationOpt = False,
    overrides: SetOpt = None,
) -> None:
    """Pick until the bin is empty or nothing reachable is left; write a JSON report."""
    if policy not in POLICIES:
        raise UnknownNameError("policy", policy, POLICIES)
    ensure_offscreen_gl()
    from binpick.cli.common import oracle_config, sim_cell_factory
    from binpick.bench.episodes import run_oracle_episodes

    cfg = cell_config(parts, part, light, seed, contamination, overrides)
    result = run_oracle_episodes(sim_cell_factory(cfg), list(range(seed, seed + episodes)), json_out,
                                 cfg.n_parts, cfg.to_dict(), oracle_config(cfg))
    s = result["summary"]
    results.print(
        f"[bold]{policy}[/]: picked {s['picked']}/{s['attempts']} attempts "
        f"({percent(s['success_rate'])}), remaining {s['remaining']}, unreachable {s['unreachable']}, "
        f"workspace violations {s['workspace_violations']}, {s['wall_s_per_pick']:.2f} s wall per pick → {json_out}"
    )


@sim_app.command("snapshot")
@friendly_errors(cell="--set", options=PART_OPTION)
def snapshot(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    parts: PartsOpt = 12,
    part: PartOpt = None,
    light: LightOpt = "strong",
    seed: SeedOpt = 0,
    contamination: ContaminationOpt = False,
    overrides: SetOpt = None,
) -> None:
    """Write every camera's RGB, depth, instance ids and calibration, and the scene's ground truth."""
    ensure_offscreen_gl()
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.snapshot import write_snapshot

    t0 = time.perf_counter()
    with console.status("building and settling the bin…"):
        cell = SimCell(cell_config(parts, part, light, seed, contamination, overrides))
    with console.status("rendering cameras and ground truth…"):
        scene = write_snapshot(cell, out)
    results.print(f"snapshot of {len(scene['parts'])} parts → {out} ({time.perf_counter() - t0:.1f} s)")
