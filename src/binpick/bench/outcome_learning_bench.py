"""``binpick bench learning``: recipe binpick over consecutive bins, with and without learning from its failures.

Both arms run the same seeded bins in the same order: mixtures of the
built-in suction parts by default, cycling through the lights, with
contamination and calibrated camera models, as ``bench compare``'s group b.
Each arm logs every attempt (:class:`~binpick.pipeline.attempt_log.AttemptLog`).

- **without**: the recipe as it is, on every bin.
- **with**: before each bin, an outcome scorer is fitted on everything the
  arm's log holds so far (:func:`~binpick.training.outcome_scorer.fit_outcome_scorer`).
  The recipe then tries last the sites the scorer gives under ``demote_below``
  chance of success. Until the log holds ``min_failures`` failures there is
  no scorer, and the bin runs as in the other arm.

The log records what the cell showed and what the loop did; nothing is
fitted on ground truth. Ground truth only scores the bins afterwards
(clearance, as everywhere). The JSON has, per arm, the bins' success and
clearance in order, the totals with Wilson 95 % intervals, and when each
scorer was fitted and on how many attempts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick.bench.compare import SUCTION_PARTS, group_stats
from binpick.bench.onboarding_seeds import wilson_interval
from binpick.bench.recipe_picks import run_bins
from binpick.bench.scorers import scorers_for
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.errors import ConfigError
from binpick.pipeline.attempt_log import AttemptLog, read_attempt_log
from binpick.recipes.registry import get_recipe
from binpick.training.outcome_scorer import fit_outcome_scorer, save_outcome_scorer
from binpick.wiring.camera_models import CameraModelsConfig, with_camera_models
from binpick.wiring.sim import recipe_cell_config, sim_workcell

__all__ = ["LearningBenchConfig", "run_learning_bench", "markdown_table"]

Say = Callable[[str], None]
ARMS = ("without", "with")
SEED_BASE = 60_000  # the bins' seeds: seed + SEED_BASE + k (apart from bench compare's groups)


@dataclass(frozen=True)
class LearningBenchConfig:
    """Attributes:
        bins: consecutive bins per arm.
        parts, n_parts: what each bin is filled with (a mixture of ``parts``), and how many.
        lights, contamination: the bins cycle through the lights; foreign objects and stains in each.
        seed: draws the bins.
        cameras: the camera models the cell reports (calibrated by default).
        l2, min_failures: the scorer's ridge weight, and the failures the log needs before one is fitted.
        demote_below: sites under this chance of success are tried last.
        recipe_overrides: settings of binpick's configuration, ``key=value``.
    """

    bins: int = 12
    parts: tuple[str, ...] = SUCTION_PARTS
    n_parts: int = 20
    lights: tuple[str, ...] = ("strong", "weak", "mixed")
    contamination: bool = True
    seed: int = 0
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)
    l2: float = 1.0
    min_failures: int = 3
    demote_below: float = 0.5
    recipe_overrides: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.bins < 1 or self.n_parts < 1 or not self.parts or not self.lights:
            raise ConfigError(f"learning bench: bins and n_parts must be >= 1 and parts and lights non-empty; got "
                              f"{self.bins}, {self.n_parts}, {list(self.parts)}, {list(self.lights)}")
        get_recipe("binpick").config([*self.recipe_overrides, f"demote_below={self.demote_below}"])


def _bin_config(cfg: LearningBenchConfig, k: int) -> SimCellConfig:
    return recipe_cell_config(SimCellConfig(parts=cfg.parts, n_parts=cfg.n_parts, seed=cfg.seed + SEED_BASE + k,
                                            light=cfg.lights[k % len(cfg.lights)], contamination=cfg.contamination),
                              "suction", None)


def _rate(k: int, n: int) -> dict:
    ci = wilson_interval(k, n)
    return {"successes": k, "n": n, "rate": k / n if n else None, "wilson95": None if ci is None else list(ci)}


def run_learning_bench(cfg: LearningBenchConfig, out_dir: Path, say: Say = lambda _m: None) -> dict:
    """Both arms on ``cfg.bins`` bins; attempt logs and scorers under ``out_dir/<arm>``; returns the record."""
    entry = get_recipe("binpick")
    base_cfg = entry.config([*cfg.recipe_overrides, f"demote_below={cfg.demote_below}"])
    first = _bin_config(cfg, 0)
    calibration = with_camera_models(dataclasses.replace(first, n_parts=0), cfg.cameras, say).calibration
    cells = [dataclasses.replace(_bin_config(cfg, k), calibration=calibration) for k in range(cfg.bins)]
    models = entry.onboard(sim_workcell(cells[0]), base_cfg, cfg.parts, say)
    record: dict = {"config": dataclasses.asdict(cfg), "arms": {}}
    for arm in ARMS:
        folder = Path(out_dir) / arm
        folder.mkdir(parents=True, exist_ok=True)
        bins, episodes = [], []
        for k, cell_cfg in enumerate(cells):
            rcfg, fitted = base_cfg, None
            if arm == "with" and k > 0:
                scorer = fit_outcome_scorer(read_attempt_log(folder).entries, l2=cfg.l2, min_failures=cfg.min_failures)
                if scorer is not None:
                    path = save_outcome_scorer(scorer, folder / f"scorer_before_bin{k}.json")
                    rcfg = dataclasses.replace(base_cfg, outcome_scorer=str(path))
                    fitted = {"attempts": scorer.n_attempts, "failures": scorer.n_failures, "path": str(path)}
            log_id = f"bin{k:03d}"
            ep = run_bins(lambda _s, c=cell_cfg: SimCell(c), [cell_cfg.seed],
                          lambda cell, r=rcfg: entry.build(cell, models, r),
                          lambda cell, r=rcfg, i=log_id, f=folder: (*scorers_for("binpick", cell, models, r),
                                                                      AttemptLog(f, i)),
                          progress=False)[0]
            episodes.append(ep)
            bins.append({"bin": k, "seed": cell_cfg.seed, "light": cell_cfg.light, "attempts": ep["attempts"],
                         "picked": ep["picked"], "success_rate": ep["success_rate"], "parts": ep["parts"],
                         "in_tray": ep["in_tray"], "clearance": ep["in_tray"] / ep["parts"] if ep["parts"] else None,
                         "scorer": fitted, "failure_reasons": ep["failure_reasons"]})
            scorer_note = "" if fitted is None else f" (scorer fitted on {fitted['attempts']} attempts)"
            say(f"{arm}: bin {k + 1}/{cfg.bins}: {ep['picked']}/{ep['attempts']} picked{scorer_note}")
        stats = group_stats(episodes, 0.0, 0)
        record["arms"][arm] = {
            "bins": bins, "success": _rate(stats["picked"], stats["attempts"]),
            "clearance": _rate(sum(b["in_tray"] for b in bins), sum(b["parts"] for b in bins)),
            "picks_per_hour": stats["picks_per_hour"], "failure_reasons": stats["failure_reasons"],
            "bins_with_a_scorer": sum(b["scorer"] is not None for b in bins)}
    return record


def markdown_table(record: dict) -> str:
    """Per arm: success and clearance over the bins in order, then the totals."""
    arms = record["arms"]
    n = len(next(iter(arms.values()))["bins"])
    out = ["| bin | " + " | ".join(f"{a}: picked / attempts" for a in arms) + " |",
           "|---|" + "---|" * len(arms)]
    for k in range(n):
        cells = []
        for a in arms:
            b = arms[a]["bins"][k]
            cells.append(f"{b['picked']} / {b['attempts']}" + (" (scorer)" if b["scorer"] else ""))
        out.append(f"| {k + 1} | " + " | ".join(cells) + " |")
    out += ["", "| arm | success | 95 % interval | clearance | picks / cell h | bins with a scorer |",
            "|---|---|---|---|---|---|"]
    for a, v in arms.items():
        s, c = v["success"], v["clearance"]
        ci = "–" if s["wilson95"] is None else f"{100 * s['wilson95'][0]:.1f}–{100 * s['wilson95'][1]:.1f} %"
        rate = "–" if s["rate"] is None else f"{100 * s['rate']:.1f} % ({s['successes']} / {s['n']})"
        clear = "–" if c["rate"] is None else f"{100 * c['rate']:.1f} %"
        pph = "–" if v["picks_per_hour"] is None else f"{v['picks_per_hour']:.0f}"
        out.append(f"| {a} | {rate} | {ci} | {clear} | {pph} | {v['bins_with_a_scorer']} |")
    return "\n".join(out) + "\n"
