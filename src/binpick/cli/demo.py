"""``binpick demo``: the main job. Until the vision recipes land, the oracle empties a 12-part bin."""

from __future__ import annotations

import time
from datetime import datetime
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from binpick.cli.common import ensure_offscreen_gl, friendly_errors, percent, results


@friendly_errors
def demo(
    parts: Annotated[int, typer.Option("--parts", help="Parts in the bin.")] = 12,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    out: Annotated[Path | None, typer.Option("--out", help="Run folder (default runs/<time>).")] = None,
) -> None:
    """Build the cell, drop a bin of mixed parts, pick them all with the oracle, print a summary."""
    ensure_offscreen_gl()
    from binpick.cell.sim.config import SimCellConfig
    from binpick.cli.common import oracle_config, sim_cell_factory
    from binpick.control.pick_run import run_oracle_episodes

    out = out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    cfg = SimCellConfig(parts=("bracket", "cuboid", "octagonal_prism"), n_parts=parts, seed=seed, light="mixed")
    results.rule("[bold]binpick demo")
    results.print(f"cell: UR5e-like arm, suction cup, 4 cameras; {parts} parts ({', '.join(cfg.parts)}), "
                  f"light '{cfg.light}', seed {seed}")
    t0 = time.perf_counter()
    result = run_oracle_episodes(sim_cell_factory(cfg), [seed], out / "pick.json", cfg.n_parts, cfg.to_dict(),
                                 oracle_config(cfg))
    table = Table(title="oracle picking (ground-truth poses)")
    table.add_column("#", justify="right")
    table.add_column("part")
    table.add_column("result")
    table.add_column("tilt °", justify="right")
    table.add_column("sim s", justify="right")
    for r in result["episodes"][0]["records"]:
        table.add_row(str(r["attempt"]), f"{r['part_name']} #{r['part_id']}", r["reason"], f"{r['tilt_deg']:.0f}",
                      f"{r['sim_s']:.1f}")
    results.print(table)
    s = result["summary"]
    results.print(
        f"picked {s['picked']}/{s['attempts']} ({percent(s['success_rate'])}), left in bin {s['remaining']}, "
        f"workspace violations {s['workspace_violations']}, {s['wall_s_per_pick']:.2f} s wall per pick, "
        f"total {time.perf_counter() - t0:.0f} s → {out / 'pick.json'}"
    )
