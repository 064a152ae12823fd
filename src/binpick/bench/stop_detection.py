"""How well a recipe decides by itself that it is done: bins run to the loop's own stop, scored by the oracle.

Every cycle an observer asks the oracle (ground truth, after the fact) whether a part it could pick is in
the bin. Per recipe over seeded bins of random size in every light:

* ``by_reason``: how the runs stopped (``bin_empty``, ``nothing_pickable``, ``capture_failed``,
  ``attempt_limit``);
* ``false_empty``: runs that stopped as ``bin_empty`` with parts still in the bin, and
  ``false_empty_pickable`` those where the oracle could still pick one (target 0);
* ``stopped_with_pickable_left``: runs, whatever their stop, that ended while the oracle could still pick
  a part (the recipe's limits: parts it does not see or cannot pick, not a wrong empty call), by reason;
* ``cycles_after_last_pickable``: in the runs that ended with nothing pickable, the cycles run after the
  last cycle that began with a pickable part (target ≤ 1: the cycle that finds the bin empty).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from binpick.bench.truth_report import oracle_can_pick
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.observer import Observer
from binpick.pipeline.pipeline import Pipeline

__all__ = ["StopBenchConfig", "PickableObserver", "measure_stops"]

Say = Callable[[str], None]


@dataclass(frozen=True)
class StopBenchConfig:
    """The bins of the stop measurement: ``bins`` seeded bins (``seed + i``) of ``n_parts`` parts (drawn,
    inclusive), lights taken in turn, of ``parts`` mixed (empty: the bench's own parts; a recipe that learns
    its parts is onboarded on these first)."""

    bins: int = 30
    parts: tuple[str, ...] = ()
    n_parts: tuple[int, int] = (3, 8)
    lights: tuple[str, ...] = ("strong", "weak", "mixed")
    seed: int = 9000


class PickableObserver(Observer):
    """Records, at the start of every cycle, whether the oracle could pick a part of the bin."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell
        self.pickable: dict[int, bool] = {}

    def on_cycle(self, cycle: int) -> None:
        self.pickable[cycle] = oracle_can_pick(self.cell)


def measure_stops(parts: tuple[str, ...], build: Callable[[SimCell], Pipeline], cfg: StopBenchConfig,
                  prepare_cell: Callable[[SimCellConfig], SimCellConfig] | None = None,
                  say: Say = lambda _m: None) -> dict:
    """Run ``cfg.bins`` bins to the loop's own stop and score the stops (module docstring)."""
    rng = np.random.default_rng(cfg.seed)
    bins = []
    for i in range(cfg.bins):
        n = int(rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1))
        light = cfg.lights[i % len(cfg.lights)]
        cell_cfg = SimCellConfig(parts=tuple(parts), n_parts=n, seed=cfg.seed + i, light=light)
        cell = SimCell(prepare_cell(cell_cfg) if prepare_cell else cell_cfg)
        watcher = PickableObserver(cell)
        run = run_pipeline(cell, build(cell), [watcher])
        left = len(cell.parts_in_bin())
        pickable_left = oracle_can_pick(cell)
        last = max((c for c, p in watcher.pickable.items() if p), default=0)
        bins.append({"seed": cfg.seed + i, "light": light, "parts": n, "picked": run.picked, "attempts": run.attempts,
                     "left": left, "stop_reason": run.stop_reason, "stop_detail": run.stop_detail,
                     "cycles": run.cycles, "pickable_left": pickable_left,
                     "cycles_after_last_pickable": None if pickable_left else run.cycles - last})
        say(f"  stop bin {i + 1}/{cfg.bins} ({light}, {n} parts): {run.picked} picked, {left} left, "
            f"{run.stop_reason} after {run.cycles} cycles")
    after = [b["cycles_after_last_pickable"] for b in bins if b["cycles_after_last_pickable"] is not None]
    return {
        "bins": len(bins), "parts": list(parts), "lights": list(cfg.lights),
        "by_reason": dict(Counter(b["stop_reason"] for b in bins)),
        "false_empty": sum(b["stop_reason"] == "bin_empty" and b["left"] > 0 for b in bins),
        "false_empty_pickable": sum(b["stop_reason"] == "bin_empty" and b["pickable_left"] for b in bins),
        "stopped_with_pickable_left": sum(b["pickable_left"] for b in bins),
        "stopped_with_pickable_left_by_reason": dict(Counter(b["stop_reason"] for b in bins if b["pickable_left"])),
        "cycles_after_last_pickable": {"bins": len(after), "mean": float(np.mean(after)) if after else None,
                                       "max": max(after) if after else None, "counts": dict(Counter(after))},
        "detail": bins,
    }


def stop_markdown(stops: dict | None) -> list[str]:
    """Markdown lines of a stop measurement (nothing when the bench made none)."""
    if not stops or "false_empty" not in stops:
        return []
    after = stops["cycles_after_last_pickable"]
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(stops["by_reason"].items()))
    left = ", ".join(f"{k} {v}" for k, v in sorted(stops["stopped_with_pickable_left_by_reason"].items())) or "none"
    mean = "–" if after["mean"] is None else f"{after['mean']:.2f}"
    return ["", f"## Stop decisions ({stops['bins']} bins of {', '.join(stops['parts'])}, "
                f"{'/'.join(stops['lights'])} light)", "",
            "| measure | value | target |", "|---|---|---|",
            f"| stops | {reasons} | – |",
            f"| stopped as bin_empty with a part the oracle could pick left | {stops['false_empty_pickable']} | 0 |",
            f"| stopped as bin_empty with any part left | {stops['false_empty']} | – |",
            f"| ended with a part the oracle could pick left, any stop | {stops['stopped_with_pickable_left']} "
            f"({left}) | – |",
            f"| cycles after the last pickable part (mean / max over {after['bins']} bins) | {mean} / "
            f"{after['max']} | ≤ 1 |"]
