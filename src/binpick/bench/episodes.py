"""Run a policy over one or more episodes (seeds) and write the JSON report."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
)

from binpick.atomic_io import write_json_atomic
from binpick.bench.oracle import OracleConfig, run_oracle
from binpick.bench.pick_report import OracleAttempt, PickRunReport, combine_reports

CellFactory = Callable[[int], object]  # seed → a Cell that is also a GroundTruthSource
Policy = Callable[[object, Callable[[OracleAttempt], None]], PickRunReport]  # (cell, on_attempt) → report


def run_oracle_episodes(
    make_cell: CellFactory,
    seeds: list[int],
    json_out: Path | None,
    n_parts: int,
    config_record: dict,
    oracle: OracleConfig | None = None,
) -> dict:
    """Empty one bin per seed with the oracle; returns (and writes) episodes + summary."""
    oracle = oracle or OracleConfig()
    return run_episodes(make_cell, seeds, json_out, n_parts, config_record,
                        lambda cell, on_attempt: run_oracle(cell, cell, oracle, progress=on_attempt))


def run_episodes(
    make_cell: CellFactory,
    seeds: list[int],
    json_out: Path | None,
    n_parts: int,
    config_record: dict,
    policy: Policy,
) -> dict:
    """Empty one bin per seed with ``policy``; returns (and writes) episodes + summary."""
    reports: list[PickRunReport] = []
    episodes = []
    first_cell = make_cell(seeds[0])  # a bad part or config fails here, before any progress is drawn
    with Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"), TimeElapsedColumn(), transient=False,
        console=Console(stderr=True),
    ) as bar:
        for seed in seeds:
            task = bar.add_task(f"seed {seed}: settling bin", total=n_parts, info="")
            t0 = time.perf_counter()
            cell = first_cell if seed == seeds[0] else make_cell(seed)
            bar.update(task, description=f"seed {seed}: picking")

            def on_attempt(rec, task=task):
                bar.advance(task, 1 if rec.success else 0)
                bar.update(task, info=f"last: {rec.reason[:60]}")

            report = policy(cell, on_attempt)
            report = report.with_cell_counters(**cell.safety_counters())
            bar.update(task, completed=report.picked, info=f"{report.picked} picked in {time.perf_counter() - t0:.0f} s")
            reports.append(report)
            episodes.append({"seed": seed, **report.to_dict()})
    result = {"config": config_record, "summary": combine_reports(reports), "episodes": episodes}
    result.update({k: v for k, v in result["summary"].items() if k != "episodes"})
    result["records"] = [dict(r, seed=e["seed"]) for e in episodes for r in e["records"]]
    if json_out is not None:
        write_json_atomic(json_out, result)
    return result
