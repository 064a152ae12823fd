"""``binpick run --recipe NAME``: a vision recipe empties a fresh bin in the cell."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import (PART_OPTION, ContaminationOpt, LightOpt, PartOpt, PartsOpt, SeedOpt,
                                camera_models_config, cell_config, console, ensure_offscreen_gl, friendly_errors,
                                percent, results)


@friendly_errors(cell="--cell", recipe="--set", options=PART_OPTION)
def run(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the run's JSON report.")],
    recipe: Annotated[str, typer.Option("--recipe", help="Recipe: binpick (no training), two-level, "
                                                         "unet-watershed, pose-hierarchy, selfsup-grasp, "
                                                         "watershed-stereo.")] = "binpick",
    parts: PartsOpt = 12,
    part: PartOpt = None,
    light: LightOpt = "strong",
    seed: SeedOpt = 0,
    episodes: Annotated[int, typer.Option("--episodes", help="Bins to empty, seeds S, S+1, …")] = 1,
    contamination: ContaminationOpt = False,
    cell_overrides: Annotated[list[str] | None, typer.Option(
        "--cell", help="A cell.yaml (parts, tool, calibrated cameras), or a cell config field, e.g. "
                       "--cell faults.slip_rate=0.05.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a recipe config field, e.g. --set controller.max_iterations=5; "
                      "--set cameras.models=truth reports the simulator's own camera models.")] = None,
    attempt_log: Annotated[Path | None, typer.Option(
        "--attempt-log", help="Append every attempt's image crops, candidate and outcome to this folder "
                              "(attempts.jsonl and crops/; one run id per bin, seed<S>).")] = None,
) -> None:
    """Onboard the part if needed (cached), then pick until the recipe decides the bin is empty."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.recipe_picks import run_bins, summarise
    from binpick.bench.scorers import scorers_for
    from binpick.cell.sim.cell import SimCell

    entry, cfg, recipe_cfg, models, _steps = _onboarded(recipe, parts, part, light, seed, contamination,
                                                        cell_overrides, overrides)
    from binpick.pipeline.attempt_log import AttemptLog

    def observers(cell):
        scorers = tuple(scorers_for(recipe, cell, models, recipe_cfg))
        if attempt_log is None:
            return scorers
        return (*scorers, AttemptLog(attempt_log, f"{recipe}_seed{cell.config.seed}"))

    eps = run_bins(lambda s: SimCell(dataclasses.replace(cfg, seed=s)), list(range(seed, seed + episodes)),
                   lambda cell: entry.build(cell, models, recipe_cfg), observers)
    s = summarise(eps)
    result = {"recipe": recipe, "config": {"cell": cfg.to_dict(), "recipe_config": dataclasses.asdict(recipe_cfg)},
              "models": str(getattr(models, "root", "")), "summary": s, **s,
              "stop_reason": eps[-1]["stop_reason"], "stop_detail": eps[-1]["stop_detail"], "episodes": eps,
              "attempt_log": None if attempt_log is None else str(attempt_log)}
    write_json_atomic(json_out, result)
    results.print(
        f"[bold]{recipe}[/]: picked {s['picked']}/{s['attempts']} attempts ({percent(s['success_rate'])}), "
        f"remaining {s['remaining']}, stopped: {result['stop_reason']} ({result['stop_detail']}); "
        f"{_recipe_line(s)}{s['wall_s_per_pick']:.2f} s wall per pick → {json_out}")


def _onboarded(recipe, parts, part, light, seed, contamination, cell_overrides, overrides):
    """``(recipe entry, cell config, recipe config, models, cache steps)``: the recipe onboarded in the
    simulated cell the options describe (from the cache where it was before)."""
    from binpick.pipeline.cache import recorded_steps
    from binpick.recipes.registry import get_recipe
    from binpick.wiring.camera_models import with_camera_models
    from binpick.wiring.sim import recipe_cell_config, sim_workcell

    entry = get_recipe(recipe)
    cameras, overrides = camera_models_config(overrides)
    cfg = cell_config(parts, part or list(entry.default_parts), light, seed, contamination, cell_overrides,
                      lambda c: recipe_cell_config(c, entry.needs.tool_kind, entry.needs.overhead_depth_px))
    recipe_cfg = entry.config(overrides)  # bad settings fail here, before any work
    cfg = with_camera_models(cfg, cameras, lambda m: console.print(f"[cyan]{m}"))
    with recorded_steps() as steps:
        models = entry.onboard(sim_workcell(cfg), recipe_cfg, cfg.parts, lambda m: console.print(f"[cyan]{m}"))
    return entry, cfg, recipe_cfg, models, steps


@friendly_errors(cell="--cell", recipe="--set", options=PART_OPTION)
def onboard(
    recipe: Annotated[str, typer.Option("--recipe", help="Recipe to onboard: binpick, two-level, unet-watershed, "
                                                         "pose-hierarchy, selfsup-grasp, watershed-stereo.")] = "binpick",
    part: PartOpt = None,
    seed: SeedOpt = 0,
    cell_overrides: Annotated[list[str] | None, typer.Option(
        "--cell", help="A cell.yaml, or a cell config field.")] = None,
    overrides: Annotated[list[str] | None, typer.Option("--set", help="Override a recipe config field.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Also write the cache steps here.")] = None,
) -> None:
    """Onboard a recipe for the parts now (collect, synthesise, train; cached and resumable), pick later."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic

    _entry, _cfg, _rcfg, models, steps = _onboarded(recipe, 12, part, "strong", seed, False, cell_overrides,
                                                    overrides)
    doc = {"recipe": recipe, "models": str(getattr(models, "root", "") or ""), "steps": steps}
    if json_out is not None:
        write_json_atomic(json_out, doc)
    built = [s for s in steps if not s["cached"]]
    results.print(f"[bold]{recipe}[/] onboarded: {len(steps)} cache steps ({len(built)} built now, "
                  f"{sum(s['build_s'] or 0 for s in built):.1f} s)" + "".join(f"\n  {s['scope']}/{s['step']}: "
                  f"{s['folder']}" for s in steps))


def _recipe_line(s: dict) -> str:
    """The recipe-specific statistics a run measured, as ``name value, `` pieces."""
    shown = {"iterations_mean": "iterations mean {}", "first_level_error_mm_mean": "first-level error {} mm",
             "class_accuracy": "class accuracy {}", "pick_point_error_mm_mean": "pick-point error {} mm",
             "inference_s_mean": "inference {} s"}
    return "".join(fmt.format(s[k]) + ", " for k, fmt in shown.items() if s.get(k) is not None)
