"""Picking episodes every recipe bench (and ``binpick run``) runs: seeded bins, one pipeline run each,
scored from the simulator's ground truth by observers after the fact, one summary."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
)

from binpick.bench.truth_report import truth_outcome
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.observer import Observer
from binpick.pipeline.pipeline import Pipeline
from binpick.pipeline.record import AttemptRecord, flat_metrics

__all__ = ["bench_picks", "run_bins", "flat_record", "summarise", "RECIPE_STATS"]

BuildPipeline = Callable[[SimCell], Pipeline]
MakeObservers = Callable[[SimCell], Sequence[Observer]]

# Per-record values the summaries average (over the picks that ran), under these names.
RECIPE_STATS = {
    "iterations": ("iterations_mean", "iterations_max"),
    "first_level_error_mm": ("first_level_error_mm_mean",),
    "cfn_error_mm": ("cfn_error_mm_mean",),
    "first_level_s": ("first_level_s_mean",),
    "class_correct": ("class_accuracy",),
    "pick_point_error_mm": ("pick_point_error_mm_mean",),
    "aligning_iterations": ("aligning_iterations_mean",),
    "inference_s": ("inference_s_mean",),
}


def flat_record(record: AttemptRecord, seed: int | None = None) -> dict:
    """One record as flat JSON: its core fields, the candidate's summary, every stage metric and every
    score by name (scores last: ground truth wins over the recipe's own estimate, e.g. ``tilt_deg``), and
    the nested ``metrics`` as recorded."""
    core = {k: v for k, v in record.to_dict().items() if k not in ("candidate", "metrics", "scores")}
    out = {**core, **dict(record.candidate), **flat_metrics(record.metrics), **dict(record.scores),
           "metrics": {k: dict(v) for k, v in record.metrics.items()}}
    if seed is not None:
        out["seed"] = seed
    return out


def run_bins(make_cell: Callable[[int], SimCell], seeds: Sequence[int], build: BuildPipeline,
             observers: MakeObservers = lambda _c: (), progress: bool = True) -> list[dict]:
    """One pipeline run per seeded bin, with a progress bar (unless ``progress`` is False); per episode the
    run and its truth outcome."""
    episodes = []
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[info]}"), TimeElapsedColumn(), console=Console(stderr=True),
                  disable=not progress) as bar:
        for seed in seeds:
            task = bar.add_task(f"seed {seed}: settling bin", total=None, info="")
            t0 = time.perf_counter()
            cell = make_cell(seed)
            bar.update(task, description=f"seed {seed}: picking", total=len(cell.parts_in_bin()))

            def say(msg: str, task=task) -> None:
                bar.update(task, info=f"last: {msg[:60]}")
                if msg.endswith(": picked"):
                    bar.advance(task, 1)

            run = run_pipeline(cell, build(cell), observers(cell), say)
            outcome = truth_outcome(cell, run)
            bar.update(task, info=f"{run.picked} picked, {run.stop_reason} in {time.perf_counter() - t0:.0f} s")
            episodes.append({"seed": seed, **run.summary(), **outcome,
                             "records": [flat_record(r, seed) for r in run.records]})
    return episodes


def _stat(records: list[dict], key: str, fn) -> float | None:
    vals = [float(r[key]) for r in records if r.get(key) is not None]
    return None if not vals else round(float(fn(vals)), 3)


def summarise(episodes: list[dict]) -> dict:
    """Totals over episodes: attempts (picks run), picked, success rate, where the parts ended, why picks
    failed and why runs stopped, time per pick, and the recipes' own statistics (:data:`RECIPE_STATS`)."""
    records = [r for e in episodes for r in e["records"]]
    picks = [r for r in records if r["executed"]]
    attempts, picked = len(picks), sum(r["success"] for r in picks)
    per = max(picked, 1)
    out = {
        "episodes": len(episodes), "attempts": attempts, "picked": picked,
        "success_rate": picked / attempts if attempts else None,
        "parts": sum(e["parts"] for e in episodes), "remaining": sum(e["remaining"] for e in episodes),
        "in_tray": sum(e["in_tray"] for e in episodes), "lost": sum(e["lost"] for e in episodes),
        "workspace_violations": sum(e["workspace_violations"] for e in episodes),
        "refused_moves": sum(e["refused_moves"] for e in episodes),
        "sim_s_per_pick": sum(e["sim_s"] for e in episodes) / per,
        "wall_s_per_pick": sum(e["wall_s"] for e in episodes) / per,
        "failure_reasons": dict(sum((Counter(e["failure_reasons"]) for e in episodes), Counter())),
        "rejection_reasons": dict(sum((Counter(e["rejection_reasons"]) for e in episodes), Counter())),
        "leftover_reasons": dict(sum((Counter(e["leftover_reasons"]) for e in episodes), Counter())),
        "stop_reasons": dict(Counter(e["stop_reason"] for e in episodes)),
    }
    for key, names in RECIPE_STATS.items():
        for name, fn in zip(names, (np.mean, np.max)):
            out[name] = _stat(picks, key, fn)
    out["s_per_pick"] = out["wall_s_per_pick"]
    return out


def bench_picks(parts: tuple[str, ...], n_parts: int, episodes: int, seed: int, build: BuildPipeline,
                lights: tuple[str, ...] = ("strong", "weak", "mixed"), contamination: bool = False,
                prepare_cell: Callable[[SimCellConfig], SimCellConfig] | None = None,
                observers: MakeObservers = lambda _c: ()) -> dict:
    """Empty ``episodes`` bins (seeds ``seed + 5000 + i``, each in a light drawn from ``lights``; the cell's
    config passed through ``prepare_cell``, e.g. the recipe's tool and sensors) with the pipeline ``build``
    makes for each cell; returns the summary plus ``lights``, ``episodes`` and ``records``."""
    rng = np.random.default_rng(seed)
    seeds = [seed + 5000 + i for i in range(episodes)]
    light_of = {s: lights[int(rng.integers(len(lights)))] for s in seeds}

    def make_cell(s: int) -> SimCell:
        cfg = SimCellConfig(parts=parts, n_parts=n_parts, seed=s, light=light_of[s], contamination=contamination)
        return SimCell(prepare_cell(cfg) if prepare_cell else cfg)

    eps = run_bins(make_cell, seeds, build, observers)
    records = [r for e in eps for r in e["records"]]
    return {**summarise(eps), "lights": light_of, "records": records,
            "episodes_detail": [{k: v for k, v in e.items() if k != "records"} for e in eps]}
