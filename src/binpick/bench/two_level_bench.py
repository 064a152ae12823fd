"""``binpick bench two-level``: seed 000's experiments reproduced in the cell.

* Table 1: locators trained on datasets A–D, each tested under low, strong,
  mixed and mixed + contamination light: the share of first-level fixes after
  which the part lies wholly inside both wrist cameras' views. Every variant is
  tested on the same scenes.
* Fig 9: mean absolute x and y error of the first level (same trials): of its
  output (the CFN refined on the overhead crop), and of the CFN alone (the paper's).
* Fig 11: pixel F1 (eq 25–27) on wrist_left images taken from the standard pose
  perturbed in yaw, pitch, roll and distance: of the part silhouette the second
  level takes (``f1``) and of the network's whole output (``f1_network``, where
  false silhouettes elsewhere in the view count too).
* §4.3: picks in random light with interferents: success, servo iterations,
  first-level time, time per pick.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from binpick.bench.recipe_picks import bench_picks
from binpick.bench.scorers import TwoLevelScorer, part_centres
from binpick.bench.stop_detection import StopBenchConfig, measure_stops
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import (
    R_TOOL_DOWN,
    invert_T,
    make_T,
    rotation_about_axis,
    transform_points,
)
from binpick.perception.blobs import find_blobs, nearest_blob
from binpick.pipeline.avoid import AvoidList
from binpick.pipeline.stages import StageContext
from binpick.recipes.two_level import TwoLevelRecipeConfig, build_pipeline, build_stages
from binpick.recipes.two_level_models import ModelSet, OnboardingConfig, onboard
from binpick.wiring.camera_models import CameraModelsConfig, reporting, with_camera_models
from binpick.wiring.sim import sim_workcell

__all__ = ["TwoLevelBenchConfig", "CONDITIONS", "F1_CONDITIONS", "run_two_level_bench", "pixel_f1"]

Say = Callable[[str], None]

# Table 1's test conditions → (light preset, contamination)
CONDITIONS: dict[str, tuple[str, bool]] = {
    "low": ("weak", False), "strong": ("strong", False), "mixed": ("mixed", False),
    "mixed+cntm": ("mixed", True),
}
# Fig 11: (axis, angle in degrees, distance offset in metres). Yaw turns the view about the base x
# axis through the part, pitch about base y, roll about the vertical (the tool axis).
F1_CONDITIONS: dict[str, tuple[str, float, float]] = {
    "standard": ("z", 0.0, 0.0), "long": ("z", 0.0, 0.08), "short": ("z", 0.0, -0.08),
    "yaw+10": ("x", 10.0, 0.0), "yaw-10": ("x", -10.0, 0.0), "yaw+20": ("x", 20.0, 0.0), "yaw-20": ("x", -20.0, 0.0),
    "pitch+10": ("y", 10.0, 0.0), "pitch-10": ("y", -10.0, 0.0), "pitch+20": ("y", 20.0, 0.0),
    "pitch-20": ("y", -20.0, 0.0), "roll30": ("z", 30.0, 0.0), "roll60": ("z", 60.0, 0.0),
}
PAPER = {
    "table1": {"A": {"low": 0.0, "strong": 0.9, "mixed": 0.5, "mixed+cntm": 0.9},
               "B": {"low": 0.0, "strong": 0.0, "mixed": 0.0, "mixed+cntm": 0.0},
               "C": {"low": 1.0, "strong": 1.0, "mixed": 1.0, "mixed+cntm": 0.8},
               "D": {"low": 1.0, "strong": 1.0, "mixed": 1.0, "mixed+cntm": 0.9}},
    "position_error_mm": {"D": {"x": 1.9, "y": 1.5}},
    "f1": {"standard": 0.92},
    "picks": {"success_rate": 1.0, "iterations_mean": 3.5, "iterations_max": 8, "first_level_s": 1.2,
              "s_per_pick": 32.0},
}


@dataclass(frozen=True)
class TwoLevelBenchConfig:
    part: str = "cuboid"
    variants: tuple[str, ...] = ("A", "B", "C", "D")
    table1_trials: int = 25  # scenes per condition (every variant sees the same ones)
    f1_images: int = 15  # per Fig-11 condition: 13 × 15 = 195 images, as the paper
    pick_episodes: int = 16
    pick_parts: int = 9  # parts per bin: 16 × 9 = 144 parts, for ≥ 100 attempts though some stay in the bins
    seed: int = 1000  # scenes are seeded from here; the models from the onboarding seed
    other_variant_epochs: int | None = None  # locator epochs for the variants other than the recipe's (quick)
    # the paper's own first level as a row of its own: the arm moved above the CFN's answer alone (no fine step)
    paper_faithful: bool = True
    onboarding: OnboardingConfig = field(default_factory=OnboardingConfig)
    recipe: TwoLevelRecipeConfig = field(default_factory=TwoLevelRecipeConfig)
    stops: StopBenchConfig = field(default_factory=StopBenchConfig)  # bins run to the recipe's own stop
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)  # calibrated or the simulator's own

    @classmethod
    def quick(cls) -> TwoLevelBenchConfig:
        return cls(table1_trials=6, f1_images=4, pick_episodes=2, pick_parts=6, other_variant_epochs=8,
                   stops=StopBenchConfig(bins=6))


def pixel_f1(pred: np.ndarray, truth: np.ndarray) -> float:
    """Eq (27): ``2·TP / (2·TP + FP + FN)`` of two boolean masks (1.0 when both are empty)."""
    tp = int(np.sum(pred & truth))
    fp, fn = int(np.sum(pred & ~truth)), int(np.sum(~pred & truth))
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)


def run_two_level_bench(cfg: TwoLevelBenchConfig, say: Say = lambda _m: None) -> dict:
    """Every experiment; the JSON the bars read (``table1``, ``position_error_mm``, ``f1``, ``picks``)."""
    t0 = time.perf_counter()
    base_cell = with_camera_models(SimCellConfig(parts=(cfg.part,), n_parts=1, seed=cfg.seed), cfg.cameras, say)
    prep = reporting(base_cell.calibration)
    work = sim_workcell(base_cell)
    models = {v: onboard(work, _onboarding_for(cfg, v), base_cell.parts, say, locator_variant=v)
              for v in cfg.variants}
    say("table 1 and fig 9: first-level trials")
    table1, errors, cfn_errors, table1_cfn = _table1(cfg, base_cell, models, say)
    say("fig 11: second-level F1")
    f1, f1_network = _f1(cfg, base_cell, models[cfg.onboarding.variant])
    say("§4.3: picking")
    picks = _picks(cfg, models[cfg.onboarding.variant], prep)
    stop_parts = cfg.stops.parts or (cfg.part,)
    say(f"stop decisions: {cfg.stops.bins} bins of {', '.join(stop_parts)} run to the recipe's own stop")
    recipe_models = models[cfg.onboarding.variant] if stop_parts == (cfg.part,) else onboard(
        sim_workcell(prep(SimCellConfig(parts=stop_parts, n_parts=1))), cfg.onboarding, stop_parts, say)
    stops = measure_stops(stop_parts, lambda c: build_pipeline(c, recipe_models, cfg.recipe), cfg.stops,
                          prepare_cell=prep, say=say)
    return {"stop_reasons": stops,
        "table1": table1, "table1_cfn_alone": table1_cfn, "position_error_mm": errors, "cfn_position_error_mm": cfn_errors, "f1": f1,
        "f1_network": f1_network, "picks": picks, "paper": PAPER,
        "config": dataclasses.asdict(cfg), "seconds": time.perf_counter() - t0,
        "models": {v: str(m.locator) for v, m in models.items()},
    }


def _onboarding_for(cfg: TwoLevelBenchConfig, variant: str) -> OnboardingConfig:
    """The recipe's own onboarding for its variant; in quick mode, shorter locator training for the others."""
    if variant == cfg.onboarding.variant or cfg.other_variant_epochs is None:
        return cfg.onboarding
    locator = dataclasses.replace(cfg.onboarding.locator, epochs=cfg.other_variant_epochs)
    return dataclasses.replace(cfg.onboarding, locator=locator)


def _table1(cfg: TwoLevelBenchConfig, base: SimCellConfig, models: dict[str, ModelSet], say: Say):
    hits = {v: {c: [] for c in CONDITIONS} for v in cfg.variants}
    cfn_hits = {v: {c: [] for c in CONDITIONS} for v in cfg.variants}  # the paper's first level: the CFN alone
    errs = {v: {c: [] for c in CONDITIONS} for v in cfg.variants}  # (first level, CFN alone) |dx|, |dy| in mm
    for c_i, (cond, (light, cntm)) in enumerate(CONDITIONS.items()):
        cell = SimCell(dataclasses.replace(base, light=light, contamination=cntm, seed=cfg.seed + 100 * c_i))
        stages = {v: build_stages(cell, m, cfg.recipe) for v, m in models.items()}
        ctx = StageContext(cell, AvoidList(cfg.recipe.loop.avoid))
        rng = np.random.default_rng([cfg.seed, c_i])
        for trial in range(cfg.table1_trials):
            if trial:
                cell.reset(cfg.seed + 100 * c_i + trial)
            _place_randomly(cell, rng)
            centre = next(iter(part_centres(cell).values()))
            for v, st in stages.items():
                _, fix = st.first_level.still_fix(ctx)
                ok = fix is not None and st.stereo.move_above(fix.point_base_m, ctx) and _in_both_wrist_views(cell)
                hits[v][cond].append(bool(ok))
                if cfg.paper_faithful:
                    cfn_ok = fix is not None and st.stereo.move_above(fix.cfn_answer_base_m, ctx) and \
                        _in_both_wrist_views(cell)
                    cfn_hits[v][cond].append(bool(cfn_ok))
                if fix is not None:
                    errs[v][cond].append(np.r_[np.abs(fix.point_base_m[:2] - centre),
                                               np.abs(fix.cfn_answer_base_m[:2] - centre)] * 1000)
        say(f"  {cond}: " + ", ".join(f"{v} {np.mean(hits[v][cond]):.0%}" for v in cfg.variants))
    table1 = {v: {c: float(np.mean(h)) for c, h in hits[v].items()} for v in cfg.variants}
    table1_cfn = {v: {c: float(np.mean(h)) for c, h in cfn_hits[v].items() if h} for v in cfg.variants} \
        if cfg.paper_faithful else {}
    return table1, _error_table(errs, 0), _error_table(errs, 2), table1_cfn


def _error_table(errs: dict[str, dict[str, list[np.ndarray]]], col: int) -> dict:
    """Per variant: mean |dx|, |dy| (mm) over every condition's trials, and per condition."""
    out = {}
    for v, by_cond in errs.items():
        every = [e for es in by_cond.values() for e in es]
        if not every:
            continue
        out[v] = {"x": float(np.mean([e[col] for e in every])), "y": float(np.mean([e[col + 1] for e in every])),
                  "n": len(every), "by_condition": {
                      c: {"x": float(np.mean([e[col] for e in es])), "y": float(np.mean([e[col + 1] for e in es]))}
                      for c, es in by_cond.items() if es}}
    return out


def _place_randomly(cell: SimCell, rng: np.random.Generator, margin_m: float = 0.06) -> None:
    """The bin's one part laid flat at a uniform random position and heading (seed 000: "randomly placed")."""
    b = cell.config.bin
    half = np.asarray(b.inner_size_m) / 2 - margin_m
    xy = np.asarray(b.center_xy_m) + rng.uniform(-1, 1, 2) * half
    cell.place_part(1, (float(xy[0]), float(xy[1])), float(rng.uniform(0, 2 * np.pi)))


def _in_both_wrist_views(cell: SimCell) -> bool:
    """The part lies wholly inside both wrist images (its mask does not touch their borders)."""
    for cam in ("wrist_left", "wrist_right"):
        inst = cell.render_truth(cam)["instances"] > 0
        if inst.sum() < 50 or inst[0].any() or inst[-1].any() or inst[:, 0].any() or inst[:, -1].any():
            return False
    return True


def _f1(cfg: TwoLevelBenchConfig, base: SimCellConfig, models: ModelSet) -> tuple[dict, dict]:
    """Per Fig-11 condition: F1 of the silhouette the second level takes (the one nearest the tool axis,
    :func:`binpick.perception.stereo_part.locate_in_pair`'s choice) and F1 of the network's whole output."""
    cell = SimCell(dataclasses.replace(base, light="mixed", seed=cfg.seed + 7000))
    segment = build_stages(cell, models, cfg.recipe).stereo.segment
    stereo = cfg.recipe.controller.stereo
    h = cfg.recipe.controller.standard_height_m
    scores: dict[str, list[tuple[float, float]]] = {c: [] for c in F1_CONDITIONS}
    rng = np.random.default_rng([cfg.seed, 7000])
    for i in range(cfg.f1_images):
        if i:
            cell.reset(cfg.seed + 7000 + i)
        _place_randomly(cell, rng, margin_m=0.12)
        centre = next(iter(part_centres(cell).values()))
        top = np.r_[centre, cell.part_surface_points(1)[:, 2].max()]
        for cond, (axis, deg, dz) in F1_CONDITIONS.items():
            T = _viewpoint(top, h + dz, axis, np.radians(deg))
            T_ok = cell.reachable_tool_pose(T, yaw_search=False)
            if T_ok is None:
                continue
            cell.move_tool(T_ok, 0.8)
            frame = cell.capture("wrist_left")
            truth = cell.render_truth("wrist_left")["instances"] > 0
            prob = segment(frame.rgb)
            expected = project_points(transform_points(invert_T(frame.T_base_camera), top[None]), frame.intrinsics)[0]
            blob = nearest_blob(find_blobs(prob, stereo.threshold, stereo.min_area_px), expected)
            taken = blob.mask if blob is not None else np.zeros_like(truth)
            scores[cond].append((pixel_f1(taken, truth), pixel_f1(prob > 0.5, truth)))
        cell.home()

    def table(k: int) -> dict:
        return {c: (float(np.mean([s[k] for s in v])) if v else None) for c, v in scores.items()} | {
            "_images": {c: len(v) for c, v in scores.items()}}

    return table(0), table(1)


def _viewpoint(point: np.ndarray, height_m: float, axis: str, angle_rad: float) -> np.ndarray:
    """The standard pose (tool straight down, ``height_m`` above ``point``) turned about ``point``."""
    T_std = make_T(R_TOOL_DOWN, point + [0.0, 0.0, height_m])
    if angle_rad == 0.0:
        return T_std
    R = rotation_about_axis(np.eye(3)["xyz".index(axis)], angle_rad)
    T_turn = make_T(R, point - R @ point)  # rotation about the line through ``point``
    return T_turn @ T_std


def _picks(cfg: TwoLevelBenchConfig, models: ModelSet, prep: Callable[[SimCellConfig], SimCellConfig]) -> dict:
    s = bench_picks((cfg.part,), cfg.pick_parts, cfg.pick_episodes, cfg.seed,
                    lambda cell: build_pipeline(cell, models, cfg.recipe), contamination=True, prepare_cell=prep,
                    observers=lambda cell: [TwoLevelScorer(cell)])
    return {"attempts": s["attempts"], "picked": s["picked"], "success_rate": s["success_rate"],
            "iterations_mean": s["iterations_mean"], "iterations_max": s["iterations_max"],
            "first_level_s": s["first_level_s_mean"], "first_level_error_mm": s["first_level_error_mm_mean"],
            "cfn_error_mm": s["cfn_error_mm_mean"],
            "s_per_pick": s["wall_s_per_pick"], "sim_s_per_pick": s["sim_s_per_pick"],
            "remaining": s["remaining"], "failure_reasons": s["failure_reasons"], "lights": s["lights"],
            "stop_reasons": s["stop_reasons"]}
