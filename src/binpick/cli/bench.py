"""``binpick bench …``: measured numbers, written to JSON."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.bench_runs import write_bench
from binpick.cli.common import SeedOpt, console, ensure_offscreen_gl, friendly_errors, percent, results

bench_app = typer.Typer(help="Benchmarks that write measured numbers to JSON.", no_args_is_help=True)


@bench_app.command("sim")
@friendly_errors
def sim(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    repeats: Annotated[int, typer.Option(help="Renders per camera and kind (median reported).")] = 20,
    steps: Annotated[int, typer.Option(help="Physics steps per measurement.")] = 2000,
) -> None:
    """Physics steps/s with 10 and 20 parts, render ms per camera (RGB, depth, segmentation), IK ms per solve."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.sim_bench import bench_sim

    with console.status("benchmarking…") as status:
        result = bench_sim(repeats=repeats, steps=steps, progress=lambda m: status.update(f"benchmarking {m}…"))
    write_json_atomic(json_out, result)
    for k, v in result["physics"].items():
        results.print(f"physics {k}: {v['steps_per_s_sleeping_allowed']:.0f} steps/s "
                      f"(all awake {v['steps_per_s_all_awake']:.0f})")
    for cam, v in result["render_ms"].items():
        results.print(f"render {cam}: rgb {v['rgb_ms']:.1f} ms, depth {v['depth_ms']:.1f} ms, "
                      f"segmentation {v['segmentation_ms']:.1f} ms")
    results.print(f"IK: {result['ik']['ms_per_solve']:.2f} ms per solve → {json_out}")


@bench_app.command("synth")
@friendly_errors
def synth(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
) -> None:
    """Synthesis images/s: series 1 (256×256) and series 2, all cores and one process."""
    from binpick.atomic_io import write_json_atomic
    from binpick.synth import bench_synthesis

    with console.status("benchmarking synthesis…"):
        result = bench_synthesis()
    write_json_atomic(json_out, result)
    results.print(f"series 1: {result['series1_img_per_s']:.0f} img/s (1 process {result['series1_img_per_s_1proc']:.0f}); "
                  f"series 2: {result['series2_img_per_s']:.0f} img/s → {json_out}")


@bench_app.command("models")
@friendly_errors
def models(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    repeats: Annotated[int, typer.Option(help="Timed runs per model and thread count (median reported).")] = 300,
) -> None:
    """Batch-1 ONNX Runtime latency of every registered network at its working input size, 1 and 2 threads."""
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.models_bench import bench_models

    if repeats < 1:
        raise typer.BadParameter("repeats must be >= 1")
    with console.status("benchmarking models…") as status:
        result = bench_models(repeats=repeats, progress=lambda m: status.update(f"benchmarking {m}…"))
    write_json_atomic(json_out, result)
    for name, v in result.items():
        if not name.startswith("_"):
            shape = "×".join(str(s) for s in v["input_shape"])
            results.print(f"{name} ({v['params']:,} params, {shape}): {v['ms_1thread']:.2f} ms (1 thread), "
                          f"{v['ms_2threads']:.2f} ms (2 threads)")
    results.print(f"→ {json_out}")


OnboardingSeedsOpt = Annotated[int, typer.Option(
    "--onboarding-seeds", help="Repeat onboarding and the measurements this many times, each onboarding with "
                               "its own seeds: every figure as mean, min and max, Wilson 95 % intervals.")]
CellFileOpt = Annotated[Path | None, typer.Option(
    "--cell", help="A cell.yaml: the camera models its calibration files give are the ones the cell reports "
                   "(instead of calibrating in the cell); the bench's own parts and scenes stay.")]


def _with_cell_file(overrides: list[str] | None, cell_file: Path | None) -> list[str]:
    """The bench overrides plus ``cameras.cell_file`` when ``--cell`` names a file."""
    return list(overrides or []) + ([f"cameras.cell_file={cell_file}"] if cell_file is not None else [])


@bench_app.command("depth")
@friendly_errors(cell="--cell")
def depth(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    frames: Annotated[int, typer.Option("--frames", help="Cell frames to measure (bins of seeds 0, 1, …).")] = 4,
    real_dir: Annotated[Path, typer.Option(
        "--real-dir", help="Folder holding arc-bins/ and uois-tabletop/ (real RGB-D frames); missing: skipped.")
    ] = Path("../shared/data"),
    cell_overrides: Annotated[list[str] | None, typer.Option(
        "--cell", help="A cell config field, e.g. --cell cameras.overhead.depth_sensor.baseline_m=0.05.")] = None,
) -> None:
    """Holes (whole image, in the bin, near depth edges, on flat areas) and flying pixels of real RGB-D frames
    and of the cell's overhead depth, and whether the cell's lie within the real bin frames' range."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.bench.depth_realism import DepthRealismConfig, run_depth_realism

    if frames < 1:
        raise typer.BadParameter("frames must be >= 1")
    cfg = DepthRealismConfig(real_dir=real_dir, cell_frames=frames, cell_overrides=tuple(cell_overrides or ()))
    with console.status("measuring depth…") as status:
        result = run_depth_realism(cfg, lambda m: status.update(f"measuring {m}…"))
    write_json_atomic(json_out, result)

    def pct(v: float | None) -> str:
        return "–" if v is None else f"{100 * v:.1f} %"

    for name, m in result["frames"].items():
        results.print(f"{name}: holes {pct(m['hole_fraction'])}, in the region {pct(m['hole_fraction_region'])} "
                      f"(near edges {pct(m['hole_fraction_near_edges'])}, flat {pct(m['hole_fraction_flat'])}), "
                      f"flying {pct(m['flying_pixel_share'])}")
    for k in result["compared"]:
        r, ok = result["real_range"][k], result["cell_within_real_range"][k]
        span = "no real frames" if r is None else f"real {pct(r[0])}–{pct(r[1])}"
        results.print(f"{k}: cell mean {pct(result['cell_mean'][k])}, {span}"
                      + ("" if ok is None else (", within" if ok else ", OUTSIDE")))
    results.print(f"{result['seconds']:.0f} s → {json_out}")


@bench_app.command("two-level")
@friendly_errors(bench="--set")
def two_level(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    quick: Annotated[bool, typer.Option("--quick", help="Fewer trials (finishes within 15 minutes).")] = False,
    part: Annotated[str, typer.Option("--part", help="Part type: a built-in name or an STL/OBJ path.")] = "cuboid",
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set table1_trials=10.")] = None,
    cell_file: CellFileOpt = None,
    onboarding_seeds: OnboardingSeedsOpt = 1,
) -> None:
    """Seed 000 in the cell: Table 1 (datasets A–D × light), Fig 9, Fig 11 F1, §4.3 picks."""
    ensure_offscreen_gl()
    import dataclasses

    from binpick.bench import two_level_bench, two_level_tables
    from binpick.config_override import apply_overrides

    cfg = two_level_bench.TwoLevelBenchConfig.quick() if quick else two_level_bench.TwoLevelBenchConfig()
    cfg = apply_overrides(dataclasses.replace(cfg, part=part), _with_cell_file(overrides, cell_file))
    write_bench(json_out, cfg, onboarding_seeds, two_level_bench.PAPER, two_level_tables,
                 lambda c, _partial: two_level_bench.run_two_level_bench(c, lambda m: console.print(f"[cyan]{m}")))


@bench_app.command("unet-watershed")
@friendly_errors(bench="--set")
def unet_watershed(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    quick: Annotated[bool, typer.Option("--quick", help="Fewer sizes, bins and picks (within 15 minutes).")] = False,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set pick_episodes=4.")] = None,
    cell_file: CellFileOpt = None,
    onboarding_seeds: OnboardingSeedsOpt = 1,
) -> None:
    """Seed 002 in the cell: validation/test mean IoU, Table 2 instance F1, pick-point error, picks, sorting,
    and the same against the number of training images."""
    _run_staged_bench(json_out, "unet_watershed", "UNetWatershedBenchConfig", quick, _with_cell_file(overrides, cell_file),
                      onboarding_seeds)


@bench_app.command("pose-hierarchy")
@friendly_errors(bench="--set")
def pose_hierarchy(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    quick: Annotated[bool, typer.Option("--quick", help="Small captures, short training, few bins (within 15 "
                                                        "minutes).")] = False,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set episodes=4.")] = None,
    cell_file: CellFileOpt = None,
    onboarding_seeds: OnboardingSeedsOpt = 1,
) -> None:
    """Seed 001 in the cell: success with horizontal and with inclined parts, selection phase, eq (7.1),
    missed occlusions, pose errors, per-model ms / memory / training time, HOG time."""
    _run_staged_bench(json_out, "pose_hierarchy", "PoseHierarchyBenchConfig", quick, _with_cell_file(overrides, cell_file),
                      onboarding_seeds)


@bench_app.command("selfsup-grasp")
@friendly_errors(bench="--set")
def selfsup_grasp(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    quick: Annotated[bool, typer.Option("--quick", help="Small captures, short training, few scenes (within 15 "
                                                        "minutes).")] = False,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set test_scenes=4.")] = None,
    cell_file: CellFileOpt = None,
    onboarding_seeds: OnboardingSeedsOpt = 1,
) -> None:
    """Seed 003 in the cell: Table 3 (sampling methods), Table 4 (patches vs errors and time), mask AP,
    grasp success in cluttered bins."""
    _run_staged_bench(json_out, "selfsup_grasp", "SelfSupGraspBenchConfig", quick, _with_cell_file(overrides, cell_file),
                      onboarding_seeds)


def _run_staged_bench(json_out: Path, recipe: str, config_class: str, quick: bool, overrides: list[str] | None,
                      onboarding_seeds: int = 1) -> None:
    """Run the bench of ``recipe`` (``binpick.bench.<recipe>_bench``: ``config_class`` with its ``quick()``,
    ``run_<recipe>_bench`` and ``PAPER``; ``<recipe>_tables``: ``markdown_tables``, ``write_bench_report``),
    keeping the partial result beside ``json_out`` while it runs (a long run that stops keeps what it
    measured), then the JSON, markdown and page."""
    import importlib

    from binpick.atomic_io import write_json_atomic
    from binpick.config_override import apply_overrides

    ensure_offscreen_gl()
    bench = importlib.import_module(f"binpick.bench.{recipe}_bench")
    tables = importlib.import_module(f"binpick.bench.{recipe}_tables")
    cls = getattr(bench, config_class)
    cfg = apply_overrides(cls.quick() if quick else cls(), list(overrides or []))
    run = getattr(bench, f"run_{recipe}_bench")
    write_bench(json_out, cfg, onboarding_seeds, getattr(bench, "PAPER", None), tables,
                 lambda c, partial: run(c, lambda m: console.print(f"[cyan]{m}"),
                                        on_stage=lambda r: write_json_atomic(partial, r)))


@bench_app.command("compare")
@friendly_errors(bench="--set")
def compare(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results (markdown and HTML beside).")],
    quick: Annotated[bool, typer.Option("--quick", help="The same groups with fewer bins.")] = False,
    part: Annotated[list[str] | None, typer.Option(
        "--part", help="Add a part to group c: a built-in name or an STL/OBJ path; repeat for more.")] = None,
    recipe: Annotated[list[str] | None, typer.Option(
        "--recipe", help="Compare only these recipes (repeat); default every recipe.")] = None,
    recipe_set: Annotated[list[str] | None, typer.Option(
        "--recipe-set", help="Override one recipe's setting, e.g. --recipe-set binpick:seal.min_score=0.6.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set n_parts=10 or --set bins_per_part=2.")] = None,
    cell_file: CellFileOpt = None,
    workers: Annotated[int, typer.Option("--workers", help="Run the bins on a local Ray cluster of this many "
                                                           "workers (1: serially, no Ray).")] = 1,
    ray_address: Annotated[str | None, typer.Option("--ray-address", help="Join an existing Ray cluster (e.g. "
                                                                          "auto, or ray://head:10001).")] = None,
) -> None:
    """Every recipe on the same bins (built-in suction parts alone and mixed, random mesh parts, jaw parts),
    under strong, weak and mixed light with contamination: success, clearance, picks per cell hour,
    onboarding time, manual labels, perception ms, cycles per pick, failure reasons."""
    ensure_offscreen_gl()
    import dataclasses
    import json

    from binpick.atomic_io import write_json_atomic
    from binpick.bench.compare import CompareConfig, run_compare
    from binpick.bench.compare_tables import markdown_tables, write_bench_report
    from binpick.config_override import apply_overrides
    from binpick.parallel import Scale

    scale = Scale(workers, ray_address)
    cfg = CompareConfig.quick() if quick else CompareConfig()
    cfg = dataclasses.replace(cfg, parts=tuple(part or ()), recipes=tuple(recipe or ()),
                              recipe_overrides=tuple(recipe_set or ()))
    cfg = apply_overrides(cfg, _with_cell_file(overrides, cell_file))
    partial = json_out.with_name(json_out.stem + ".partial.json")
    resume = None
    if partial.exists():
        try:
            resume = json.loads(partial.read_text())
        except (OSError, ValueError) as e:
            console.print(f"[yellow]{partial} is unreadable ({e}); starting afresh")
    result = run_compare(cfg, json_out.parent, lambda m: console.print(f"[cyan]{m}"),
                         on_cell=lambda r: write_json_atomic(partial, r), resume=resume, scale=scale)
    write_json_atomic(json_out, result)
    partial.unlink(missing_ok=True)
    md, page = write_bench_report(result, json_out.parent, json_out.stem)
    results.print(markdown_tables(result))
    results.print(f"{result['seconds']:.0f} s → {json_out}, {md}, {page}")


@bench_app.command("learning")
@friendly_errors(bench="--set")
def learning(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results (markdown beside; the "
                                                          "attempt logs and scorers in a folder beside).")],
    bins: Annotated[int, typer.Option("--bins", help="Consecutive bins per arm.")] = 12,
    recipe_set: Annotated[list[str] | None, typer.Option(
        "--recipe-set", help="Override a setting of recipe binpick, e.g. --recipe-set seal.min_score=0.85.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a bench config field, e.g. --set n_parts=10 or --set min_failures=5.")] = None,
) -> None:
    """Recipe binpick over consecutive bins, with and without learning from its own failures: before each
    bin, a scorer fitted on the attempts logged so far puts the sites it expects to fail last."""
    ensure_offscreen_gl()
    import dataclasses
    import time

    from binpick.atomic_io import write_bytes_atomic, write_json_atomic
    from binpick.bench.outcome_learning_bench import LearningBenchConfig, markdown_table, run_learning_bench
    from binpick.config_override import apply_overrides

    cfg = apply_overrides(dataclasses.replace(LearningBenchConfig(bins=bins), recipe_overrides=tuple(recipe_set or ())),
                          overrides or [])
    t0 = time.perf_counter()
    work = json_out.with_name(json_out.stem + "_logs")
    result = run_learning_bench(cfg, work, lambda m: console.print(f"[cyan]{m}"))
    result["seconds"] = time.perf_counter() - t0
    write_json_atomic(json_out, result)
    md = json_out.with_suffix(".md")
    write_bytes_atomic(md, markdown_table(result).encode())
    results.print(markdown_table(result))
    results.print(f"{result['seconds']:.0f} s → {json_out}, {md}, logs in {work}")


@bench_app.command("soak")
@friendly_errors
def soak(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    picks: Annotated[int, typer.Option("--picks", help="Picks to run; the bin is refilled when a run ends.")] = 1000,
    recipe: Annotated[str, typer.Option("--recipe", help="The suction recipe that picks.")] = "binpick",
    faults: Annotated[str, typer.Option("--faults", help="default, none, or key=value,... of the cell's faults, "
                                                         "e.g. slip_rate=0.05,bump_every_picks=20.")] = "default",
    n_parts: Annotated[int, typer.Option("--parts", help="Parts per bin.")] = 12,
    seed: SeedOpt = 0,
    via: Annotated[str, typer.Option("--via", help="loop: the pick loop in this process; serve: through serve "
                                                   "--sim's sockets, the reference robot client as the "
                                                   "program.")] = "loop",
) -> None:
    """Continuous picking under injected faults: detection, recovery, parts, memory and descriptors."""
    ensure_offscreen_gl()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from binpick.atomic_io import write_json_atomic
    from binpick.bench.soak import SoakConfig, parse_faults, run_soak
    from binpick.bench.soak_service import run_service_soak
    from binpick.errors import UnknownNameError

    runners = {"loop": run_soak, "serve": run_service_soak}
    if via not in runners:
        raise UnknownNameError("soak driver (--via)", via, runners)
    run_soak = runners[via]
    cfg = SoakConfig(picks=picks, recipe=recipe, faults=parse_faults(faults), n_parts=n_parts, seed=seed)
    with Progress(TextColumn("[bold]soak"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console) as bar:
        task = bar.add_task("soak", total=picks)
        doc = run_soak(cfg, lambda m: console.print(f"[cyan]{m}"), lambda d, _n: bar.update(task, completed=d))
    write_json_atomic(json_out, doc)
    t = doc["faults_total"]
    results.print(f"[bold]soak[/] {recipe}: {doc['picked']}/{doc['picks']} picked "
                  f"({percent(doc['success_rate'])}"
                  + (f"; {percent(doc['success_rate_unruined'])} of picks the faults did not ruin"
                     if "success_rate_unruined" in doc else "") + f"), {doc['crashes']} crashes; faults {t['injected']} injected, {t['detected']} "
                  f"detected, {t['recovered']} recovered; parts {doc['parts']}; RSS growth "
                  f"{doc['rss_growth_mb']} MB, fds {doc['fds_start']} → {doc['fds_end']} → {json_out}")


@bench_app.command("serve")
@friendly_errors(cell="--cell")
def serve(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the results.")],
    quick: Annotated[bool, typer.Option("--quick", help="Fewer requests, cases and parts.")] = False,
    requests: Annotated[int | None, typer.Option("--requests", help="POST /detect requests (default 1000).")] = None,
    run_dir: Annotated[Path | None, typer.Option("--run-dir", help="The service's records (default: a temporary "
                                                                   "folder).")] = None,
    cell_overrides: Annotated[list[str] | None, typer.Option("--cell", help="A cell.yaml or a cell config field.")] = None,
) -> None:
    """The vision service over the twin: a bin emptied by the reference client, replay, load and fuzzing."""
    ensure_offscreen_gl()
    import dataclasses
    import tempfile

    from binpick.atomic_io import write_json_atomic
    from binpick.bench.serve_bench import ServeBenchConfig, bench_serve
    from binpick.cli.common import cell_config
    from binpick.wiring.camera_models import with_camera_models

    cfg = ServeBenchConfig.quick() if quick else ServeBenchConfig()
    if requests is not None:
        cfg = dataclasses.replace(cfg, requests=requests, warmup=min(cfg.warmup, requests // 5))
    cell = with_camera_models(cell_config(cfg.twin_parts, list(cfg.parts), "strong", cfg.seed, False, cell_overrides),
                              say=lambda m: console.print(f"[cyan]{m}"))
    with tempfile.TemporaryDirectory(prefix="binpick-serve-bench-") as tmp:
        doc = bench_serve(cell, cfg, run_dir or Path(tmp), lambda m: console.print(f"[cyan]{m}"))
    write_json_atomic(json_out, doc)
    t, f = doc["twin"], doc["fuzz"]
    results.print(f"[bold]serve[/]: detect p50 {doc['detect_ms_p50']} ms, p99 {doc['detect_ms_p99']} ms, "
                  f"{doc['errors']} errors, RSS growth {doc['rss_growth_mb']} MB; fuzz {f['cases']} cases, "
                  f"{f['server_errors']} ≥ 500, alive {f['alive']}; twin {t['picked_reported']}/{t['attempts']} picked, "
                  f"{t['delivered']}/{t['parts']} delivered; replay {doc['replay']['unchanged']}/"
                  f"{doc['replay']['cycles']} → {json_out}")
