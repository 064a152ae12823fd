"""``binpick demo``: the main job. A few photos in, an emptied bin out (seed 000's two-level recipe).

photos from the cell → calibration → synthesis → training of both networks
(cached after the first run) → the recipe empties a 12-part bin → a summary
table here and ``runs/<time>/report.html``.
"""

from __future__ import annotations

import dataclasses
import time
from datetime import datetime
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from binpick.cli.common import PART_OPTION, console, ensure_offscreen_gl, friendly_errors, percent, results

DEMO_PART = "cuboid"


@friendly_errors(options=PART_OPTION)
def demo(
    parts: Annotated[int, typer.Option("--parts", help="Parts in the bin.")] = 12,
    part: Annotated[str, typer.Option("--part", help="Part type: a built-in name or an STL/OBJ path.")] = DEMO_PART,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    light: Annotated[str, typer.Option("--light", help="Light preset of the bin: strong, weak or mixed.")] = "mixed",
    out: Annotated[Path | None, typer.Option("--out", help="Run folder (default runs/<time>).")] = None,
) -> None:
    """Onboard a part from photos, train both networks, and empty a bin with the two-level recipe."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.recipe_picks import run_bins, summarise
    from binpick.bench.scorers import TwoLevelScorer
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.recipes.overlays import two_level_overlays
    from binpick.recipes.report import write_report
    from binpick.recipes.two_level import TwoLevelRecipeConfig, build_pipeline, build_stages
    from binpick.recipes.two_level_models import onboard
    from binpick.wiring.camera_models import with_camera_models
    from binpick.wiring.sim import sim_workcell

    out = out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    recipe = TwoLevelRecipeConfig()
    results.rule("[bold]binpick demo: seed 000's two-level recipe")
    results.print(f"cell: UR5e-like arm, suction cup, overhead camera, wrist stereo pair; {parts} × {part}, "
                  f"light '{light}', seed {seed}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    cfg = with_camera_models(SimCellConfig(parts=(part,), n_parts=parts, seed=seed, light=light),
                             say=lambda m: console.print(f"[cyan]step:[/] {m}"))
    models = onboard(sim_workcell(cfg), recipe.onboarding, cfg.parts, lambda m: console.print(f"[cyan]step:[/] {m}"))
    timings["onboarding (photos, calibration, synthesis, training)"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    console.print("[cyan]step:[/] dropping the bin and imaging what the networks see")
    preview = SimCell(cfg)
    overlays = two_level_overlays(preview, build_stages(preview, models, recipe))
    console.print(f"[cyan]step:[/] picking {parts} parts")
    eps = run_bins(lambda s: SimCell(dataclasses.replace(cfg, seed=s)), [seed],
                   lambda cell: build_pipeline(cell, models, recipe), lambda cell: [TwoLevelScorer(cell)])
    s = summarise(eps)
    result = {"recipe": "two-level", "config": {"cell": cfg.to_dict(), "recipe_config": dataclasses.asdict(recipe)},
              "summary": s, **s, "stop_reason": eps[0]["stop_reason"], "stop_detail": eps[0]["stop_detail"],
              "records": eps[0]["records"], "episodes": eps}
    timings["picking"] = time.perf_counter() - t1
    write_json_atomic(out / "pick.json", result)
    report = write_report(out, models, result, overlays, timings)
    _print_table(result)
    results.print(
        f"picked {s['picked']}/{s['attempts']} ({percent(s['success_rate'])}), left in bin {s['remaining']}, "
        f"stopped: {result['stop_reason']}, iterations mean {s['iterations_mean']}, first-level error "
        f"{s['first_level_error_mm_mean']} mm, {s['wall_s_per_pick']:.2f} s wall per pick, total "
        f"{time.perf_counter() - t0:.0f} s\nreport: {report}")


def _print_table(result: dict) -> None:
    table = Table(title="two-level picking")
    for col, just in (("#", "right"), ("part", "left"), ("result", "left"), ("iterations", "right"),
                      ("1st-level error mm", "right"), ("sim s", "right")):
        table.add_column(col, justify=just)
    for r in result["records"]:
        if not r["executed"]:
            continue
        err = r.get("first_level_error_mm")
        table.add_row(str(r["attempt"]), f"{r.get('part_name', '?')} #{r.get('part_id')}", r["reason"][:50],
                      str(r.get("iterations")), "-" if err is None else f"{err:.1f}", f"{r['sim_s']:.1f}")
    results.print(table)
