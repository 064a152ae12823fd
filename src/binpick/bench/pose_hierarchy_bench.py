"""``binpick bench pose-hierarchy``: seed 001's experiments (§6.3, chapter 7) reproduced in the cell.

* Grasping success with horizontal parts (thesis: 98 % of 96 trials) and with
  parts inclined randomly up to 29° (93 % of 150 trials), each over staged bins
  (:func:`stage_bin`): horizontal bins hold every part flat on the floor at its
  own spot; random bins lay a first layer flat and lean the rest on it (about
  30°: the least a prism can lean on one of its kind) or lay them on top — the
  thesis's "random (and possibly occluded) parts". The success rate of random
  bins counts the attempts at parts that lie within 29° (+ ``tilt_tolerance_deg``)
  when selected; attempts at parts the physics tipped further are reported apart.
* The selection phase's success (thesis: 94 %): the share of selections whose part
  had no other part lying on it (:func:`covered_by_others`, ground truth at
  selection time), in the random bins. The share of failed attempts whose part
  was covered when selected is ``occlusion_miss_rate`` (the thesis: missed
  occlusions caused about 6 %).
* Eq (7.1)'s whole-system estimate from the measured rates
  (:func:`expected_performance`).
* Normal and position errors of the CNNs on a held-out pose capture (another
  seed), against the grip tolerance (±7°, ±6 mm); the detector's precision and
  recall on held-out scenes (from onboarding); the occlusion CNN's validation accuracy.
* Per CNN: batch-1 inference milliseconds and the resident memory its loaded
  session adds; the HOG detector's milliseconds per 640×480 frame and per
  778×583 image (the thesis's size); training seconds per model.

``perception="truth"`` runs the picks on the ground truth instead of the models
(:class:`TruthPerception`): an upper bound that separates the controller's
failures from perception's.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from binpick.bench.pose_hierarchy_staging import (
    TruthPerception,
    covered_by_others,
    stage_bin,
)
from binpick.bench.pose_hierarchy_timings import hog_timings, model_timings
from binpick.bench.recipe_picks import bench_picks
from binpick.bench.scorers import PoseScorer, nearest_part_3d, top_face_centres
from binpick.bench.stop_detection import StopBenchConfig, measure_stops
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.pose_config import DEFAULT_PART
from binpick.errors import ConfigError
from binpick.pipeline.cache import cache_root
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.observer import Observer
from binpick.recipes.pose_hierarchy import PoseHierarchyRecipeConfig, build_pipeline
from binpick.recipes.pose_hierarchy_models import (
    CNN_KINDS,
    PoseHierarchyModels,
    onboard_pose_hierarchy,
)
from binpick.wiring.camera_models import CameraModelsConfig, reporting, with_camera_models
from binpick.wiring.sim import sim_workcell

__all__ = ["PAPER", "PoseHierarchyBenchConfig", "run_pose_hierarchy_bench", "expected_performance",
           "scenario_rates", "headline", "scenario_picks"]

Say = Callable[[str], None]

PAPER = {
    "success_horizontal": 0.98, "trials_horizontal": 96, "success_random": 0.93, "trials_random": 150,
    "selection_success": 0.94, "expected_performance": 0.948, "horizontal_share": 0.7,
    "occlusion_miss_rate": 0.06, "occlusion_trials": 100, "aligning_iterations": 5,
    "ms": {"normal": 53.0, "position": 55.0, "occlusion": 43.0}, "memory_mb": {"normal": 166, "position": 87,
                                                                                "occlusion": 172},
    "hog_ms": 809.0, "hog_image": "778×583", "train_hours_per_model": 14.0, "pose_samples": 1726,
    "grip_tolerance": {"deg": 7.0, "mm": 6.0}, "machine": "4-core Intel i5 @ 1.6 GHz laptop, no GPU",
}
"""The thesis's numbers (§3, §6.3, chapter 7)."""


@dataclass(frozen=True)
class PoseHierarchyBenchConfig:
    """What the bench measures and how much.

    Attributes:
        part: the one part (thesis: a rotationally symmetric bracket).
        episodes, parts_per_bin: bins per scenario and parts in each (12 × 10: ≥ 100 attempts each).
        stacked_share: share of a random bin's parts laid on the first layer (:func:`stage_bin`).
        lean_deg: the range their lean is drawn from (they settle within a degree or two of it).
        max_incline_deg, tilt_tolerance_deg: the thesis's largest tilt (29°), and the slack a part may
            lie beyond it and still count as within it (the prism leans at 27.5° at the least).
        horizontal_share: eq (7.1)'s P_ph, the share of horizontal unoccluded parts (thesis: 0.7).
        heldout_pose_samples, heldout_seed: the held-out pose capture for the normal/position errors.
        timing_repeats, hog_repeats: timed runs per CNN and per HOG image size (medians).
        perception: ``"models"`` (the recipe) or ``"truth"`` (:class:`~binpick.bench.pose_hierarchy_staging.TruthPerception`,
            an upper bound).
        stops: the bins run to the recipe's own stop (:mod:`binpick.bench.stop_detection`).
        lights: picking bins draw their light from these.
        seed: the picking bins' seeds derive from it.
        recipe: the recipe's configuration (onboarding included).
        cameras: the camera models the picking cells report (calibrated, as a real cell, or the truth).
        onboard_cameras: the camera models the onboarding cell reported: ``"same"`` as ``cameras``, or
            ``"calibrated"`` / ``"truth"``, so one model set is measured under both (``--set
            cameras.models=truth --set onboard_cameras=calibrated`` reuses the calibrated onboarding).
    """

    part: str = DEFAULT_PART
    episodes: int = 12
    parts_per_bin: int = 10
    stacked_share: float = 0.4
    lean_deg: tuple[float, float] = (28.0, 32.0)
    max_incline_deg: float = 29.0
    tilt_tolerance_deg: float = 4.0
    horizontal_share: float = 0.7
    heldout_pose_samples: int = 300
    heldout_seed: int = 1
    timing_repeats: int = 200
    hog_repeats: int = 10
    perception: Literal["models", "truth"] = "models"
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    seed: int = 3000
    stops: StopBenchConfig = field(default_factory=StopBenchConfig)
    recipe: PoseHierarchyRecipeConfig = field(default_factory=PoseHierarchyRecipeConfig)
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)  # calibrated or the simulator's own
    onboard_cameras: Literal["same", "calibrated", "truth"] = "same"

    def __post_init__(self) -> None:
        if self.onboard_cameras not in ("same", "calibrated", "truth"):
            from binpick.errors import UnknownNameError

            raise UnknownNameError("onboarding camera models (onboard_cameras)", self.onboard_cameras,
                                   ("same", "calibrated", "truth"))
        if self.episodes < 1 or not 1 <= self.parts_per_bin <= 20:
            raise ConfigError(f"episodes must be >= 1 and parts_per_bin in 1..20 (flat slots in the bin), got "
                              f"{self.episodes}, {self.parts_per_bin}")
        if not 0.0 <= self.stacked_share < 1.0 or not 0.0 <= self.horizontal_share <= 1.0:
            raise ConfigError("stacked_share must be in [0, 1) and horizontal_share in [0, 1]")

    @classmethod
    def quick(cls) -> PoseHierarchyBenchConfig:
        """Small captures, short training and a few bins: within 15 minutes on the 2-core CPU."""
        from binpick.collect.detector_captures import DetectorCaptureConfig
        from binpick.collect.occlusion_captures import OcclusionCaptureConfig
        from binpick.collect.pose_config import PoseCaptureConfig
        from binpick.recipes.pose_hierarchy_models import PoseHierarchyOnboardingConfig
        from binpick.training.config import default_train_config

        onb = PoseHierarchyOnboardingConfig(
            detector_capture=DetectorCaptureConfig(n_scenes=8), detector_test_scenes=2,
            pose_capture=PoseCaptureConfig(n_samples=600), occlusion_capture=OcclusionCaptureConfig(n_scenes=12),
            normal=default_train_config("normal", epochs=25), position=default_train_config("position", epochs=25),
            occlusion=default_train_config("occlusion", epochs=10))
        return cls(episodes=2, parts_per_bin=5, heldout_pose_samples=60, timing_repeats=50, hog_repeats=3,
                   stops=StopBenchConfig(bins=6),
                   recipe=PoseHierarchyRecipeConfig(onboarding=onb, loop=dataclasses.replace(
                       PoseHierarchyRecipeConfig().loop, max_attempts=12)))


# ----------------------------------------------------------------------------- eq 7.1 and the rates


def expected_performance(success_horizontal: float | None, success_random: float | None,
                         selection_success: float | None, horizontal_share: float = 0.7) -> float | None:
    """Eq (7.1): ``R = P_ph · P_sh + P_so · P_pr · P_sr`` with ``P_pr = 1 − P_ph``.

    Args:
        success_horizontal: P_sh, grasping success with horizontal parts.
        success_random: P_sr, grasping success with randomly inclined parts.
        selection_success: P_so, the selection phase's success (1 assumed for the horizontal
            unoccluded parts).
        horizontal_share: P_ph (thesis: 0.7).

    Returns:
        R in [0, 1]; None when a rate is unknown.
    """
    if None in (success_horizontal, success_random, selection_success):
        return None
    if not 0.0 <= horizontal_share <= 1.0:
        raise ValueError(f"horizontal_share must be a share in [0, 1], got {horizontal_share}")
    return horizontal_share * success_horizontal + selection_success * (1.0 - horizontal_share) * success_random


def _in_scope(tilt_deg: float, max_deg: float) -> bool:
    """Within ``max_deg`` of upright or of upside down (the default part is the same either way up)."""
    return min(tilt_deg, 180.0 - tilt_deg) <= max_deg


def _mean(values: list) -> float | None:
    return float(np.mean(values)) if values else None


def scenario_rates(records: list[dict[str, Any]], max_tilt_deg: float) -> dict[str, Any]:
    """Rates of one scenario's attempt records (``AttemptRecord`` dicts, optionally with
    ``occluded_at_selection``).

    Returns:
        ``attempts``; ``in_scope_attempts`` and ``success_rate`` over attempts at parts tilted at most
        ``max_tilt_deg``; ``success_rate_all``; ``selection_success`` (share of selections whose part
        was not covered); ``occlusion_miss_rate`` (covered when selected, among the failed attempts);
        ``aligning_iterations_mean``; ``failure_reasons``.
    """
    scope = [r for r in records if _in_scope(float(r["tilt_deg"]), max_tilt_deg)]
    known = [r for r in records if r.get("occluded_at_selection") is not None]
    failed = [r for r in known if not r["success"]]
    reasons: dict[str, int] = {}
    for r in records:
        if not r["success"]:
            k = str(r["reason"]).split(":")[0]
            reasons[k] = reasons.get(k, 0) + 1
    return {
        "attempts": len(records), "in_scope_attempts": len(scope),
        "success_rate": _mean([bool(r["success"]) for r in scope]),
        "success_rate_all": _mean([bool(r["success"]) for r in records]),
        "selection_success": _mean([not r["occluded_at_selection"] for r in known]),
        "occlusion_miss_rate": _mean([bool(r["occluded_at_selection"]) for r in failed]),
        "aligning_iterations_mean": _mean([r["aligning_iterations"] for r in records
                                           if r.get("aligning_iterations") is not None]),
        "failure_reasons": reasons,
    }


# ----------------------------------------------------------------------------- picks


class _SelectionScorer(Observer):
    """Whether the part each selection is at lies under another (ground truth, at selection)."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell

    def on_select(self, candidate: Candidate) -> dict[str, object]:
        pid = nearest_part_3d(top_face_centres(self.cell), candidate.point_base_m)
        return {"occluded_at_selection": pid is not None and covered_by_others(self.cell, pid)}


def scenario_picks(cfg: PoseHierarchyBenchConfig, models: PoseHierarchyModels | None, scenario: str,
                   stacked_share: float, seed: int,
                   prepare_cell: Callable[[SimCellConfig], SimCellConfig] | None = None) -> dict[str, Any]:
    """One scenario's picking episodes (:func:`bench_picks`) on staged bins; its records carry
    ``occluded_at_selection`` (:func:`covered_by_others` when the part was selected), and the result
    the rates of :func:`scenario_rates` over the selections that went to the aligning stage (Alg 4's
    attempts). ``models`` may be None with ``cfg.perception == "truth"``."""

    def build(cell: SimCell):
        stage_bin(cell, np.random.default_rng([cfg.seed, cell.seed]), stacked_share, cfg.lean_deg)
        eyes = TruthPerception(cell).callables() if cfg.perception == "truth" else {}
        return build_pipeline(cell, models, cfg.recipe, **eyes)

    picks = bench_picks((cfg.part,), cfg.parts_per_bin, cfg.episodes, seed, build, cfg.lights,
                        prepare_cell=prepare_cell, observers=lambda cell: [PoseScorer(cell), _SelectionScorer(cell)])
    records = [r for r in picks["records"] if "align" in r["metrics"]]
    rates = scenario_rates(records, cfg.max_incline_deg + cfg.tilt_tolerance_deg if stacked_share else
                           cfg.tilt_tolerance_deg)
    return {"scenario": scenario, **{k: v for k, v in picks.items() if k != "records"}, "rates": rates,
            "records": picks["records"]}


# ----------------------------------------------------------------------------- the bench


def run_pose_hierarchy_bench(cfg: PoseHierarchyBenchConfig, say: Say = lambda _m: None, work_dir: Path | None = None,
                             on_stage: Callable[[dict], None] | None = None) -> dict:
    """Every measurement of the module docstring; ``on_stage`` gets the partial result after the model
    scores and timings and after each scenario's picks."""
    from binpick.collect.detector_captures import load_detector_samples
    from binpick.collect.pose_captures import capture_pose_dataset
    from binpick.training.pose_evaluation import evaluate_pose_models

    t0 = time.perf_counter()
    stage = on_stage or (lambda _r: None)
    cell_cfg = with_camera_models(SimCellConfig(parts=(cfg.part,)), cfg.cameras, say)
    prep = reporting(cell_cfg.calibration)  # the picking cells' camera models
    if cfg.onboard_cameras != "same" and cfg.onboard_cameras != cfg.cameras.models:
        say(f"onboarding with the {cfg.onboard_cameras} camera models, picking with the {cfg.cameras.models} ones")
        cell_cfg = with_camera_models(SimCellConfig(parts=(cfg.part,)),
                                      dataclasses.replace(cfg.cameras, models=cfg.onboard_cameras), say)
    onb = cfg.recipe.onboarding
    cell = sim_workcell(cell_cfg)
    models = onboard_pose_hierarchy(cell, onb, cell_cfg.parts, say)
    done = models.done
    work = Path(work_dir or cache_root() / "bench-pose-hierarchy")
    say(f"capturing {cfg.heldout_pose_samples} held-out pose samples (seed {cfg.heldout_seed})")
    held = capture_pose_dataset(work / f"heldout-{cfg.heldout_pose_samples}-seed{cfg.heldout_seed}", cell,
                                dataclasses.replace(onb.pose_capture, n_samples=cfg.heldout_pose_samples,
                                                    seed=cfg.heldout_seed), say)
    errors = evaluate_pose_models(models.normal, models.position, held, threads=cfg.recipe.threads, tta=cfg.recipe.tta)
    say("timing the CNNs and the HOG detector")
    timings = model_timings({k: models.model_dir(k) for k in CNN_KINDS}, cfg.timing_repeats, cfg.recipe.threads)
    frames = load_detector_samples(models.detector_data,
                                   slice(onb.detector_capture.n_scenes - onb.detector_test_scenes, None)).frames
    metrics = done["metrics"]
    res: dict[str, Any] = {
        "paper": PAPER, "config": dataclasses.asdict(cfg), "models": str(models.root),
        "pose_errors": errors, "detector": metrics["detector"],
        "occlusion_val_accuracy": metrics["occlusion"]["best"].get("val_accuracy"),
        "ms": {k: v["ms"] for k, v in timings.items()}, "memory_mb": {k: v["memory_mb"] for k, v in timings.items()},
        **hog_timings(models.detector, frames[0], cfg.hog_repeats),
        "train_seconds": done["train_seconds"],
        "training": {k: {"params": metrics[k].get("params"), "n_train": metrics[k].get("n_train"),
                         "epochs_run": metrics[k].get("epochs_run"), "best": metrics[k].get("best")}
                     for k in CNN_KINDS},
        "scenarios": {},
    }
    stage(res)
    for scenario, share, offset in (("horizontal", 0.0, 0), ("random", cfg.stacked_share, 500)):
        say(f"picking, {scenario} parts: {cfg.episodes} bins × {cfg.parts_per_bin} parts")
        res["scenarios"][scenario] = scenario_picks(cfg, models, scenario, share, cfg.seed + offset, prep)
        stage(res)
    res.update(headline(res["scenarios"], cfg.horizontal_share))
    say(f"stop decisions: {cfg.stops.bins} bins run to the recipe's own stop")
    if cfg.stops.parts and cfg.stops.parts != (cfg.part,):
        raise ConfigError(f"recipe pose-hierarchy learns one part ({cfg.part}): the stop bins hold it alone")
    res["stop_reasons"] = measure_stops((cfg.part,), lambda c: build_pipeline(c, models, cfg.recipe), cfg.stops,
                                        prepare_cell=prep, say=say)
    res["seconds"] = time.perf_counter() - t0
    return res


def headline(scenarios: dict[str, dict], horizontal_share: float) -> dict[str, float | None]:
    """The JSON fields the bars read, from the scenarios' rates: success with horizontal and with random
    parts, the selection phase's success and the failures from missed occlusions (random bins), eq (7.1);
    and the mean aligning iterations over every attempt."""
    h = scenarios.get("horizontal", {}).get("rates", {})
    r = scenarios.get("random", {}).get("rates", {})
    out = {"success_horizontal": h.get("success_rate"), "success_random": r.get("success_rate"),
           "selection_success": r.get("selection_success"), "occlusion_miss_rate": r.get("occlusion_miss_rate")}
    out["expected_performance"] = expected_performance(out["success_horizontal"], out["success_random"],
                                                       out["selection_success"], horizontal_share)
    iters = [rec["aligning_iterations"] for s in scenarios.values() for rec in s.get("records", [])
             if rec.get("aligning_iterations") is not None]
    out["aligning_iterations_mean"] = _mean(iters)
    return out
