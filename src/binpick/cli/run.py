"""``binpick run --recipe NAME``: a vision recipe empties a fresh bin in the cell."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import (ContaminationOpt, LightOpt, PartOpt, PartsOpt, SeedOpt, cell_config, console,
                                ensure_offscreen_gl, friendly_errors, percent, results)


@friendly_errors
def run(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the run's JSON report.")],
    recipe: Annotated[str, typer.Option("--recipe", help="Recipe: two-level, unet-watershed, pose-hierarchy, selfsup-grasp.")] = "two-level",
    parts: PartsOpt = 12,
    part: PartOpt = None,
    light: LightOpt = "strong",
    seed: SeedOpt = 0,
    episodes: Annotated[int, typer.Option("--episodes", help="Bins to empty, seeds S, S+1, …")] = 1,
    contamination: ContaminationOpt = False,
    cell_overrides: Annotated[list[str] | None, typer.Option(
        "--cell", help="Override a cell config field, e.g. --cell faults.slip_rate=0.05.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a recipe config field, e.g. --set controller.max_iterations=5.")] = None,
) -> None:
    """Onboard the part if needed (photos → synthesis → training, cached), then pick until the bin is empty."""
    ensure_offscreen_gl()
    from binpick.cli.common import sim_cell_factory
    from binpick.control.pick_run import run_episodes
    from binpick.recipes.registry import get_recipe
    from binpick.recipes.summary import recipe_summary

    entry = get_recipe(recipe)
    # Default parts: the recipe's (the cuboid for most: the bracket's hollow side defeats
    # centroid-based suction, see the README's limits).
    cfg = cell_config(parts, part or list(entry.default_parts), light, seed, contamination, cell_overrides,
                      entry.prepare_cell)
    policy, recipe_cfg, models = entry.make_policy(cfg, overrides, lambda m: console.print(f"[cyan]{m}"))
    record = {"recipe": recipe, "cell": cfg.to_dict(), "recipe_config": recipe_cfg, "models": str(models.root)}
    result = run_episodes(sim_cell_factory(cfg), list(range(seed, seed + episodes)), None, cfg.n_parts,
                          record, policy)
    result = recipe_summary(result)
    from binpick.atomic_io import write_json_atomic

    write_json_atomic(json_out, result)
    s = result["summary"]
    results.print(
        f"[bold]{recipe}[/]: picked {s['picked']}/{s['attempts']} attempts ({percent(s['success_rate'])}), "
        f"remaining {s['remaining']}, {_recipe_line(s)}{s['wall_s_per_pick']:.2f} s wall per pick → {json_out}")


def _recipe_line(s: dict) -> str:
    """The recipe-specific statistics a run measured, as ``name value, `` pieces."""
    shown = {"iterations_mean": "iterations mean {}", "first_level_error_mm_mean": "first-level error {} mm",
             "class_accuracy": "class accuracy {}", "pick_point_error_mm_mean": "pick-point error {} mm",
             "inference_s_mean": "inference {} s"}
    return "".join(fmt.format(s[k]) + ", " for k, fmt in shown.items() if s.get(k) is not None)
