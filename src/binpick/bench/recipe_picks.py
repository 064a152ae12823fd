"""Picking episodes every recipe bench runs: seeded bins in random light, one summary."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig

__all__ = ["bench_picks"]


def bench_picks(parts: tuple[str, ...], n_parts: int, episodes: int, seed: int, policy: Callable,
                lights: tuple[str, ...] = ("strong", "weak", "mixed"), contamination: bool = False,
                prepare_cell: Callable[[SimCellConfig], SimCellConfig] | None = None) -> dict:
    """Empty ``episodes`` bins (seeds ``seed + 5000 + i``, each in a light drawn from ``lights``; the cell's
    config passed through ``prepare_cell``, e.g. the recipe's tool and sensors) with ``policy`` (see
    :func:`binpick.control.pick_run.run_episodes`); returns the run's summary plus ``lights`` and ``records``."""
    from binpick.control.pick_run import run_episodes
    from binpick.recipes.summary import recipe_summary

    rng = np.random.default_rng(seed)
    seeds = [seed + 5000 + i for i in range(episodes)]
    light_of = {s: lights[int(rng.integers(len(lights)))] for s in seeds}

    def make_cell(s: int) -> SimCell:
        cfg = SimCellConfig(parts=parts, n_parts=n_parts, seed=s, light=light_of[s], contamination=contamination)
        return SimCell(prepare_cell(cfg) if prepare_cell else cfg)

    result = recipe_summary(run_episodes(make_cell, seeds, None, n_parts, {"lights": light_of}, policy))
    return {**result["summary"], "lights": light_of, "records": result["records"]}
