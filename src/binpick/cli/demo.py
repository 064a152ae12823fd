"""``binpick demo``: the main job. binpick's own recipe empties a mixed bin with no training, then learns
the parts from their meshes and sorts a second bin by class.

camera calibration and the empty bin's reference depth (the cell's set-up, cached) → class-agnostic depth
segments and seal-scored suction sites → the recipe empties a 12-part mixed bin → a summary table here and
``runs/<time>/report.html``; then learned mode (a small U-Net taught from the parts' meshes rendered in the
cell, about two minutes, cached) empties another bin into the tray's class slots → ``runs/<time>/learned/``
(``--no-learned`` skips it). ``--recipe two-level`` runs seed 000's recipe instead (photos → synthesis →
training of both networks, cached after the first run).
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
DEMO_MIX = ("cuboid", "cube", "octagonal_prism")


@friendly_errors(options=PART_OPTION)
def demo(
    parts: Annotated[int, typer.Option("--parts", help="Parts in the bin.")] = 12,
    part: Annotated[list[str] | None, typer.Option(
        "--part", help="Part type: a built-in name or an STL/OBJ path; repeat for a mixture "
                       "(default: cuboid, cube and octagonal prism mixed; two-level: cuboid).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    light: Annotated[str, typer.Option("--light", help="Light preset of the bin: strong, weak or mixed.")] = "mixed",
    recipe: Annotated[str, typer.Option("--recipe", help="binpick (no training) or two-level (seed 000).")] = "binpick",
    out: Annotated[Path | None, typer.Option("--out", help="Run folder (default runs/<time>).")] = None,
    learned: Annotated[bool, typer.Option("--learned/--no-learned", help="binpick: then learned mode, sorting a "
                                                                         "second bin by class.")] = True,
) -> None:
    """Empty a mixed bin with binpick's own recipe (no training); ``--recipe two-level`` onboards a part from
    photos, trains both networks and empties a bin with seed 000's recipe."""
    from binpick.errors import UnknownNameError

    if recipe not in ("binpick", "two-level"):
        raise UnknownNameError("demo recipe", recipe, ("binpick", "two-level"))
    out = out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    if recipe == "binpick":
        _binpick_demo(parts, tuple(part or DEMO_MIX), seed, light, out, learned)
    else:
        _two_level_demo(parts, (part or [DEMO_PART])[0], seed, light, out)


def _binpick_demo(parts: int, kinds: tuple[str, ...], seed: int, light: str, out: Path, learned: bool = True) -> None:
    ensure_offscreen_gl()
    from binpick.bench.scorers import PartScorer
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.recipes.binpick import BinpickConfig, build_pipeline, depth_suction_stage, onboard
    from binpick.recipes.detect_files import candidate_record, detect_frame, overlay
    from binpick.recipes.report import write_pick_report
    from binpick.wiring.camera_models import with_camera_models
    from binpick.wiring.sim import sim_workcell

    recipe = BinpickConfig()
    say = lambda m: console.print(f"[cyan]step:[/] {m}")  # noqa: E731
    results.rule("[bold]binpick demo: binpick's own recipe, no training")
    results.print(f"cell: UR5e-like arm, suction cup, overhead RGB-D camera; {parts} parts of {', '.join(kinds)} "
                  f"mixed, light '{light}', contamination, seed {seed}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    cfg = with_camera_models(SimCellConfig(parts=kinds, n_parts=parts, seed=seed, light=light, contamination=True),
                             say=say)
    models = onboard(sim_workcell(cfg), recipe, cfg.parts, say)
    timings["cell set-up (camera calibration, empty-bin depth; no training)"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    say("dropping the bin and finding suction sites in the overhead depth")
    preview = SimCell(cfg)
    preview.home()
    frame = preview.capture("overhead")
    candidates, ms = detect_frame(depth_suction_stage(preview, models, recipe), frame)
    records = [candidate_record(c, frame, True) for c in candidates]
    say(f"{len(candidates)} suction sites in {ms:.0f} ms; picking {parts} parts")
    result = _pick_one_bin("binpick", cfg, recipe, lambda cell: build_pipeline(cell, models, recipe),
                           lambda cell: [PartScorer(cell)], out)
    s = result["summary"]
    timings["picking"] = time.perf_counter() - t1
    line = (f"picked {s['picked']}/{s['attempts']} ({percent(s['success_rate'])}), left in bin {s['remaining']}, "
            f"stopped: {result['stop_reason']}, {s['sim_s_per_pick']:.2f} s cell time and "
            f"{s['wall_s_per_pick']:.2f} s wall per pick, onboarding: none")
    report = write_pick_report(out, result, {"overhead_candidates": overlay(frame, candidates, records)}, timings,
                               "binpick demo: binpick's own recipe", line)
    _print_table(result, "binpick picking", (("seal score", "score", "{:.2f}"), ("tilt °", "tilt_deg", "{:.0f}")))
    results.print(f"{line}, total {time.perf_counter() - t0:.0f} s\nreport: {report}")
    if learned:
        _learned_demo(cfg, seed, out / "learned", t0)


def _learned_demo(cfg, seed: int, out: Path, t0: float) -> None:
    """Learned mode on the same cell and parts: onboarding (rendered bins → U-Net), then a bin sorted by class."""
    from binpick.bench.scorers import ClassScorer
    from binpick.recipes.binpick import BinpickConfig, build_pipeline, onboard
    from binpick.recipes.report import write_pick_report
    from binpick.wiring.sim import sim_workcell

    recipe = BinpickConfig(mode="learned")
    say = lambda m: console.print(f"[cyan]step:[/] {m}")  # noqa: E731
    results.rule("[bold]binpick demo: learned mode, sorting by class (taught from the parts' meshes)")
    t1 = time.perf_counter()
    models = onboard(sim_workcell(cfg), recipe, cfg.parts, say)
    timings = {"learned onboarding (bins rendered in the cell, U-Net training; cached)": time.perf_counter() - t1}
    t2 = time.perf_counter()
    bin_cfg = dataclasses.replace(cfg, seed=seed + 1)
    say(f"picking a second bin (seed {seed + 1}) into the tray's slots: {', '.join(models.unet.class_names)}")
    result = _pick_one_bin("binpick", bin_cfg, recipe, lambda cell: build_pipeline(cell, models, recipe),
                           lambda cell: [ClassScorer(cell, models.unet.class_of_part)], out)
    timings["picking"] = time.perf_counter() - t2
    s = result["summary"]
    judged = [r["class_correct"] for r in result["records"] if r["executed"] and r["success"]
              and r.get("class_correct") is not None]
    line = (f"picked {s['picked']}/{s['attempts']} ({percent(s['success_rate'])}), left in bin {s['remaining']}, "
            f"in their class's slot {sum(judged)}/{len(judged)}, stopped: {result['stop_reason']}, "
            f"onboarding {timings[next(iter(timings))]:.0f} s")
    report = write_pick_report(out, result, {}, timings, "binpick demo: learned mode, sorted by class", line)
    _print_table(result, "binpick learned mode", (("class", "class_name", "{}"), ("right slot", "class_correct", "{}")))
    results.print(f"{line}, total {time.perf_counter() - t0:.0f} s\nreport: {report}")


def _two_level_demo(parts: int, part: str, seed: int, light: str, out: Path) -> None:
    ensure_offscreen_gl()
    from binpick.bench.scorers import TwoLevelScorer
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.recipes.overlays import two_level_overlays
    from binpick.recipes.report import write_report
    from binpick.recipes.two_level import TwoLevelRecipeConfig, build_pipeline, build_stages
    from binpick.recipes.two_level_models import onboard
    from binpick.wiring.camera_models import with_camera_models
    from binpick.wiring.sim import sim_workcell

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
    result = _pick_one_bin("two-level", cfg, recipe, lambda cell: build_pipeline(cell, models, recipe),
                           lambda cell: [TwoLevelScorer(cell)], out)
    s = result["summary"]
    timings["picking"] = time.perf_counter() - t1
    report = write_report(out, models, result, overlays, timings)
    _print_table(result, "two-level picking", (("iterations", "iterations", "{}"),
                                                ("1st-level error mm", "first_level_error_mm", "{:.1f}")))
    results.print(
        f"picked {s['picked']}/{s['attempts']} ({percent(s['success_rate'])}), left in bin {s['remaining']}, "
        f"stopped: {result['stop_reason']}, iterations mean {s['iterations_mean']}, first-level error "
        f"{s['first_level_error_mm_mean']} mm, {s['wall_s_per_pick']:.2f} s wall per pick, total "
        f"{time.perf_counter() - t0:.0f} s\nreport: {report}")


def _pick_one_bin(name: str, cfg, recipe, build, observers, out: Path) -> dict:
    """Empty the bin of ``cfg`` (its seed) with the pipeline ``build`` makes, scored by ``observers``; the run's
    record, also written to ``out/pick.json``."""
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.recipe_picks import run_bins, summarise
    from binpick.cell.sim.cell import SimCell

    eps = run_bins(lambda s: SimCell(dataclasses.replace(cfg, seed=s)), [cfg.seed], build, observers)
    s = summarise(eps)
    result = {"recipe": name, "config": {"cell": cfg.to_dict(), "recipe_config": dataclasses.asdict(recipe)},
              "summary": s, **s, "stop_reason": eps[0]["stop_reason"], "stop_detail": eps[0]["stop_detail"],
              "records": eps[0]["records"], "episodes": eps}
    write_json_atomic(out / "pick.json", result)
    return result


def _print_table(result: dict, title: str, columns: tuple[tuple[str, str, str], ...]) -> None:
    """The executed picks: number, part, result, then ``columns`` (header, record key, format), then sim s."""
    table = Table(title=title)
    for col, just in (("#", "right"), ("part", "left"), ("result", "left"), *((c[0], "right") for c in columns),
                      ("sim s", "right")):
        table.add_column(col, justify=just)
    for r in result["records"]:
        if not r["executed"]:
            continue
        extra = ["-" if r.get(key) is None else fmt.format(r[key]) for _h, key, fmt in columns]
        table.add_row(str(r["attempt"]), f"{r.get('part_name', '?')} #{r.get('part_id')}", r["reason"][:50],
                      *extra, f"{r['sim_s']:.1f}")
    results.print(table)
