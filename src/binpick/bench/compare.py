"""``binpick bench compare``: every recipe on the same bins, with the same seeds, parts, lights and
contamination.

Groups (each bin drawn once, then run by every recipe that can pick it):

* ``a``: 20-part bins of each built-in suction part (bins of a part cycle through the lights);
* ``b``: mixtures of all built-in suction parts;
* ``c``: parts from mesh files no recipe was tuned on: meshes the bench draws itself with random shape
  parameters (:mod:`binpick.bench.mesh_parts`), plus any given;
* ``jaw`` and ``jaw_mixed``: the jaw parts alone and mixed, for the jaw recipes.

A recipe onboards once per part set it meets (group a: per part; b: the mixture; c: per mesh), timed;
a recipe that cannot onboard a set (pose-hierarchy learns one part) is listed under ``skipped`` with
its reason. The bins are scored after the fact by the cell's truth (where every part ended); nothing
steers a run. Per recipe and group: success, clearance, picks per hour of cell time, onboarding time,
manual labels, median perception ms per cycle, cycles per pick and failure reasons; ``all`` sums every
group of a recipe.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from binpick.bench.mesh_parts import random_mesh_parts
from binpick.bench.recipe_picks import run_bins, summarise
from binpick.bench.scorers import scorers_for
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.parts import load_part
from binpick.errors import BinpickError, ConfigError
from binpick.parallel import Scale, cluster, map_tasks
from binpick.pipeline.cache import digest, recorded_steps
from binpick.recipes.registry import JAW_PARTS, RECIPES, get_recipe
from binpick.wiring.camera_models import CameraModelsConfig, with_camera_models
from binpick.wiring.sim import recipe_cell_config, sim_workcell

__all__ = ["CompareConfig", "SUCTION_PARTS", "GROUPS", "BinSpec", "compare_bins", "run_compare", "group_stats"]

Say = Callable[[str], None]
SUCTION_PARTS: tuple[str, ...] = ("bracket", "cube", "cuboid", "hinge_plate", "octagonal_prism")
GROUPS: dict[str, str] = {
    "a": "20-part bins of each built-in suction part",
    "b": "mixtures of all built-in suction parts",
    "c": "parts from mesh files no recipe was tuned on",
    "jaw": "jaw parts, one kind per bin",
    "jaw_mixed": "mixtures of the jaw parts",
}
TOOL_GROUPS = {"suction": ("a", "b", "c"), "jaw": ("jaw", "jaw_mixed")}


@dataclass(frozen=True)
class CompareConfig:
    """What the comparison runs (counts of bins, parts per bin; the seed draws every bin).

    Attributes:
        recipes: which recipes (empty: every registered one).
        suction_parts, jaw_parts: the built-in parts of groups a and b, and of the jaw groups.
        parts: extra parts for group c (mesh paths or built-in names), beside the random meshes.
        random_meshes: meshes drawn for group c (``seed`` draws their shapes).
        n_parts: parts per bin.
        bins_per_part: bins of each part in groups a, c and jaw.
        mixture_bins: bins in groups b and jaw_mixed.
        lights: the light presets the bins cycle through.
        contamination: foreign objects and stains in every bin.
        seed: the bins' seeds and the meshes' shapes derive from it.
        cameras: which camera models the cell reports (calibrated, as a real cell, by default).
        recipe_overrides: ``"recipe:key=value"`` settings of one recipe's configuration.
    """

    recipes: tuple[str, ...] = ()
    suction_parts: tuple[str, ...] = SUCTION_PARTS
    jaw_parts: tuple[str, ...] = JAW_PARTS
    parts: tuple[str, ...] = ()
    random_meshes: int = 3
    n_parts: int = 20
    bins_per_part: int = 3
    mixture_bins: int = 6
    lights: tuple[str, ...] = ("strong", "weak", "mixed")
    contamination: bool = True
    seed: int = 0
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)
    recipe_overrides: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in self.recipes:
            get_recipe(name)
        for o in self.recipe_overrides:
            name, _, setting = o.partition(":")
            if "=" not in setting:
                raise ConfigError(f"compare: recipe setting {o!r} must look like recipe:key=value, e.g. "
                                  "binpick:seal.min_score=0.6")
            get_recipe(name).config([setting])  # a bad key or value fails here, before any work

        if self.n_parts < 1 or self.bins_per_part < 1 or self.mixture_bins < 1 or self.random_meshes < 0:
            raise ConfigError(f"compare: n_parts, bins_per_part and mixture_bins must be >= 1 and random_meshes "
                              f">= 0; got {self.n_parts}, {self.bins_per_part}, {self.mixture_bins}, "
                              f"{self.random_meshes}")
        if not self.lights:
            raise ConfigError("compare: lights is empty; give at least one of strong, weak, mixed")

    @classmethod
    def quick(cls) -> CompareConfig:
        """The same groups with fewer bins: one bin per part, three mixtures."""
        return cls(bins_per_part=1, mixture_bins=3)

    def recipe_names(self) -> tuple[str, ...]:
        return self.recipes or tuple(RECIPES)

    def recipe_config(self, name: str):
        """Recipe ``name``'s configuration with its ``recipe_overrides``."""
        return get_recipe(name).config([o.partition(":")[2] for o in self.recipe_overrides
                                        if o.partition(":")[0] == name])


@dataclass(frozen=True)
class BinSpec:
    """One bin of the comparison: its group, its parts (what the recipe onboards) and its draw."""

    group: str
    parts: tuple[str, ...]
    seed: int
    light: str


def compare_bins(cfg: CompareConfig, mesh_parts: tuple[str, ...]) -> list[BinSpec]:
    """Every bin of every group; the same list for every recipe."""
    bins: list[BinSpec] = []
    lights = cfg.lights

    def per_part(group: str, parts: tuple[str, ...], base: int) -> None:
        for i, part in enumerate(parts):
            for k in range(cfg.bins_per_part):
                bins.append(BinSpec(group, (part,), cfg.seed + base + 100 * i + k, lights[(i + k) % len(lights)]))

    def mixed(group: str, parts: tuple[str, ...], base: int) -> None:
        for k in range(cfg.mixture_bins):
            bins.append(BinSpec(group, parts, cfg.seed + base + k, lights[k % len(lights)]))

    per_part("a", cfg.suction_parts, 10_000)
    mixed("b", cfg.suction_parts, 20_000)
    per_part("c", mesh_parts, 30_000)
    per_part("jaw", cfg.jaw_parts, 40_000)
    mixed("jaw_mixed", cfg.jaw_parts, 50_000)
    return bins


PERCEPTION_KEYS = ("seconds", "inference_s")
"""Where a record keeps its perception time: the plain sense stage's ``seconds``, else a recipe's network
inference. A recipe that records neither (seed 000's first level times its looks and waits together) has
none (``perception_ms`` null), rather than a number that is not perception."""


def _cycles_perception_ms(episodes: list[dict]) -> list[float]:
    """The perception time, once per cycle (records of one cycle share it), milliseconds."""
    seen: dict[tuple[int, int], float] = {}
    for e in episodes:
        for r in e["records"]:
            key = next((k for k in PERCEPTION_KEYS if r.get(k) is not None), None)
            if key is not None:
                seen.setdefault((e["seed"], r["cycle"]), 1000.0 * float(r[key]))
    return list(seen.values())


def group_stats(episodes: list[dict], onboarding_s: float | None, manual_labels: int) -> dict:
    """The comparison's columns over ``episodes`` (bins run by one recipe)."""
    s = summarise(episodes)
    sim_s = sum(e["sim_s"] for e in episodes)
    cycles = sum(e["cycles"] for e in episodes)
    ms = _cycles_perception_ms(episodes)
    judged = [bool(r["class_correct"]) for e in episodes for r in e["records"]
              if r["executed"] and r["success"] and r.get("class_correct") is not None]
    return {
        "bins": len(episodes), "parts": s["parts"], "attempts": s["attempts"], "picked": s["picked"],
        "success_rate": s["success_rate"], "clearance": s["in_tray"] / s["parts"] if s["parts"] else None,
        "picks_per_hour": 3600.0 * s["picked"] / sim_s if sim_s > 0 else None,
        "cell_s_per_pick": sim_s / s["picked"] if s["picked"] else None,
        "onboarding_s": onboarding_s, "manual_labels": manual_labels,
        "perception_ms": statistics.median(ms) if ms else None,
        "cycles_per_pick": cycles / s["picked"] if s["picked"] else None,
        "failure_reasons": s["failure_reasons"], "leftover_reasons": s["leftover_reasons"],
        "stop_reasons": s["stop_reasons"], "lost": s["lost"], "remaining": s["remaining"],
        "workspace_violations": s["workspace_violations"],
        # recipes that sort by class: the share of the delivered parts put in their class's slot
        "sorting_accuracy": sum(judged) / len(judged) if judged else None,
    }


def _onboarding_s(steps: list[dict], wall_s: float) -> float | None:
    """Wall time the recipe's own onboarding took (now, or when its cached steps were built); the cell's
    set-up (camera calibration, empty-bin reference) is shared by every recipe and not counted."""
    own = [s for s in steps if s["scope"] != "cell" and not s["nested"]]
    if not own:
        return 0.0
    if any(s["build_s"] is None for s in own):
        return None if all(s["cached"] for s in own) else wall_s
    return float(sum(s["build_s"] for s in own))


@dataclass(frozen=True)
class OnboardJob:
    """One recipe onboarded for one part set: a task for :func:`run_onboard_job`."""

    recipe: str
    recipe_config: object
    cell_config: SimCellConfig
    parts: tuple[str, ...]


def run_onboard_job(job: OnboardJob) -> tuple[object, float | None, bool]:
    """Onboard (here, or in a Ray worker; into the shared cache): ``(models or the BinpickError that refused
    it, onboarding seconds of the recipe's own steps, whether every step came from the cache)``. Models are
    small values naming cache folders, so they travel to the episode tasks."""
    t0 = time.perf_counter()
    try:
        with recorded_steps() as steps:
            models = get_recipe(job.recipe).onboard(sim_workcell(job.cell_config), job.recipe_config, job.parts)
    except BinpickError as e:
        return e, None, False
    return models, _onboarding_s(steps, time.perf_counter() - t0), all(s["cached"] for s in steps)


@dataclass(frozen=True)
class EpisodeJob:
    """One bin of one recipe with its onboarded models: a task for :func:`run_episode_job` (its seed is the
    bin's own)."""

    recipe: str
    recipe_config: object
    cell_config: SimCellConfig
    bin: BinSpec
    models: object


def run_episode_job(job: EpisodeJob) -> dict:
    """Run one bin of the comparison (here, or in a Ray worker): one pipeline run with the job's models,
    scored by the recipe's observers; the episode's record."""
    entry = get_recipe(job.recipe)
    b, models = job.bin, job.models
    eps = run_bins(lambda _s, c=job.cell_config: SimCell(c), [b.seed],
                   lambda cell, m=models: entry.build(cell, m, job.recipe_config),
                   lambda cell, m=models: scorers_for(job.recipe, cell, m, job.recipe_config), progress=False)
    for e in eps:
        e.update(group=b.group, parts_spec=list(b.parts), light=b.light)
    return eps[0]


def run_compare(cfg: CompareConfig, out_dir: Path, say: Say = lambda _m: None,
                on_cell: Callable[[dict], None] = lambda _r: None, resume: Mapping | None = None,
                scale: Scale = Scale()) -> dict:
    """Run every recipe of ``cfg`` on every bin its tool can pick; returns the JSON record.

    ``out_dir`` receives the random meshes. ``on_cell`` gets the partial record after each recipe ×
    group; ``resume`` (such a record, of the same config) skips what it already holds. Each recipe is
    onboarded here, once per part set; its bins are tasks spread over ``scale`` (the same results for any
    number of workers: each bin has its own seed).
    """
    t_start = time.perf_counter()
    for part in cfg.parts:  # a bad mesh or name fails here, in one line, before any bin is run
        load_part(part, cup_radius_m=0.015)
    meshes = random_mesh_parts(out_dir / "meshes", cfg.random_meshes, cfg.seed) if cfg.random_meshes else ()
    mesh_parts = tuple(str(p) for p in meshes) + tuple(cfg.parts)
    if not mesh_parts:
        raise ConfigError("compare: group c has no parts; keep random_meshes >= 1 or give parts")
    bins = compare_bins(cfg, mesh_parts)
    key = digest({"config": dataclasses.asdict(cfg), "bins": [dataclasses.asdict(b) for b in bins]})
    prior = resume if resume and resume.get("key") == key else {}
    done = _resumed(prior)
    if done:
        say(f"resuming: {sum(len(v) for v in done.values())} recipe × group results kept from the partial run")
    record: dict = {"config": dataclasses.asdict(cfg), "key": key, "groups": dict(GROUPS),
                    "mesh_parts": list(mesh_parts), "recipes": done, "skipped": dict(prior.get("skipped", {})),
                    "onboarding": dict(prior.get("onboarding", {}))}
    calibrations: dict[tuple, str | None] = {}
    with cluster(scale):
        _compare_recipes(cfg, bins, record, done, calibrations, scale, say, on_cell)
    record["seconds"] = time.perf_counter() - t_start
    return _public(record)


def _compare_recipes(cfg: CompareConfig, bins: list[BinSpec], record: dict, done: dict, calibrations: dict,
                     scale: Scale, say: Say, on_cell: Callable[[dict], None]) -> None:
    """Every recipe of ``cfg`` on its bins, into ``record`` (``done``: what a resumed record holds)."""
    for name in cfg.recipe_names():
        entry = get_recipe(name)
        rcfg = cfg.recipe_config(name)
        groups = TOOL_GROUPS[entry.needs.tool_kind]
        for other, gs in TOOL_GROUPS.items():
            if other != entry.needs.tool_kind:
                for g in gs:
                    record["skipped"].setdefault(name, {})[g] = (f"{name} picks with the {entry.needs.tool_kind} "
                                                                 f"tool; group {g} is for {other} recipes")
        results = dict(done.get(name, {}))
        models_of: dict[tuple[str, ...], object] = {}
        onboard_time: dict[tuple[str, ...], float | None] = {}
        onboarding = dict(record["onboarding"].get(name, {}))
        cells: list[tuple[str, BinSpec, SimCellConfig]] = []
        for group in groups:  # every bin's cell; onboarding once per part set, then the bins, as tasks
            if group in results:
                continue
            for b in (b for b in bins if b.group == group):
                base = recipe_cell_config(SimCellConfig(parts=b.parts, n_parts=cfg.n_parts, seed=b.seed,
                                                        light=b.light, contamination=cfg.contamination),
                                          entry.needs.tool_kind, entry.needs.overhead_depth_px)
                tool_key = (entry.needs.tool_kind, entry.needs.overhead_depth_px)
                if tool_key not in calibrations:
                    calibrations[tool_key] = with_camera_models(
                        dataclasses.replace(base, parts=SUCTION_PARTS[:1] if tool_key[0] == "suction"
                                            else JAW_PARTS[:1], n_parts=0), cfg.cameras, say).calibration
                cells.append((group, b, dataclasses.replace(base, calibration=calibrations[tool_key])))
        first_cell = {}
        for _g, b, c in cells:
            first_cell.setdefault(b.parts, c)
        sets = list(first_cell)
        boarded = map_tasks(run_onboard_job, [OnboardJob(name, rcfg, first_cell[p], p) for p in sets], scale,
                            on_done=lambda i, n, name=name: say(f"{name}: onboarded {i}/{n} part sets"))
        for p, (models, seconds, cached) in zip(sets, boarded):
            models_of[p] = models
            if not isinstance(models, BinpickError):
                onboard_time[p] = seconds
                onboarding["+".join(Path(q).stem for q in p)] = {"onboarding_s": seconds, "cached": cached}
        jobs: list[EpisodeJob] = []
        for group, b, cell_cfg in cells:
            if isinstance(models_of[b.parts], BinpickError):
                record["skipped"].setdefault(name, {})[f"{group}:{'+'.join(Path(p).stem for p in b.parts)}"] = \
                    str(models_of[b.parts])
                continue
            jobs.append(EpisodeJob(name, rcfg, cell_cfg, b, models_of[b.parts]))
        say(f"{name}: {len(jobs)} bins on {scale.workers if scale.ray_address is None else 'the Ray cluster'}"
            f"{'' if scale.ray_address else ' worker(s)'}")
        eps = map_tasks(run_episode_job, jobs, scale,
                        on_done=lambda i, n, name=name: say(f"{name}: {i}/{n} bins done"))
        for group in groups:
            if group in results:
                continue
            episodes = [e for e in eps if e["group"] == group]
            if not episodes:
                continue
            sets = {tuple(e["parts_spec"]) for e in episodes}
            known = [onboard_time[p] for p in sets if onboard_time.get(p) is not None]
            results[group] = {**group_stats(episodes, sum(known) if len(known) == len(sets) else None,
                                            entry.manual_labels(rcfg)),
                              "episodes": [{k: v for k, v in e.items() if k != "records"} for e in episodes]}
            results[group]["_records"] = [dict(r, group=group) for e in episodes for r in e["records"]]
            record["recipes"][name] = {g: v for g, v in results.items()}
            record["onboarding"][name] = onboarding
            on_cell(_public(record))
        if results:
            times = [v["onboarding_s"] for v in onboarding.values()]
            total = None if any(t is None for t in times) else float(sum(times))
            results["all"] = _all_groups(results, total, entry.manual_labels(rcfg))
            record["recipes"][name] = results


def _resumed(prior: Mapping) -> dict:
    """The finished groups of a partial record, with their per-pick records put back."""
    out: dict = {}
    for name, groups in prior.get("recipes", {}).items():
        kept = {g: dict(v) for g, v in groups.items() if g != "all"}
        for g, v in kept.items():
            v["_records"] = [r for r in prior.get("records", []) if r.get("recipe") == name and r.get("group") == g]
        if kept:
            out[name] = kept
    return out


def _all_groups(results: dict, onboarding_s: float | None, manual_labels: int) -> dict:
    """``all``: every group's bins of one recipe together (``onboarding_s``: of every part set once)."""
    eps = [{**e, "records": []} for g, v in results.items() if g != "all" for e in v["episodes"]]
    records = [r for g, v in results.items() if g != "all" for r in v.get("_records", [])]
    by_seed: dict[int, list] = {}
    for r in records:
        by_seed.setdefault(r["seed"], []).append(r)
    for e in eps:
        e["records"] = by_seed.get(e["seed"], [])
    return group_stats(eps, onboarding_s, manual_labels) if eps else {}


def _public(record: dict) -> dict:
    """``record`` without the per-pick records kept for ``all`` (the JSON keeps them under ``records``)."""
    out = dict(record)
    out["recipes"] = {}
    out["records"] = []
    for name, groups in record["recipes"].items():
        out["recipes"][name] = {g: {k: v for k, v in res.items() if k != "_records"} for g, res in groups.items()}
        out["records"] += [dict(r, recipe=name) for g, res in groups.items() if g != "all"
                           for r in res.get("_records", [])]
    return out

