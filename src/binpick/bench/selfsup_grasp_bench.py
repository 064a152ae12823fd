"""``binpick bench selfsup-grasp``: seed 003's experiments reproduced in the cell.

* Table 3: on held-out cluttered bins, for each part the segmenter finds (IoU ≥ 0.5 with a true
  instance), the grasp chosen from 200 patches sampled by method 1 (the whole image), 2 (the
  detection box) and 3 (the instance contour), scored against **grasps known to succeed in the
  cell**: ``truth_trials`` grasps at random points of the part's true mask and random angles, each
  run by the cell from the same settled state, the held ones kept (:func:`known_good_grasps`). Position
  error: the distance from the chosen grasp point to the nearest known-good one (base frame, mm);
  attitude error: the smallest angle difference (mod 180°) to a known-good grasp near it
  (:func:`pose_errors`); failures beyond the paper's 30 mm or 20°.
* Table 4: method 3 with 50, 100, 200, 300, 500, 1000 patches: errors and the inference time.
* Grasp success of the recipe over the picking episodes (cluttered bins, ≥ 100 attempts in the full run).
* ``mask_ap``: COCO mask AP@[.5:.95] of the segmenter on held-out bin captures (``ap``: box and mask
  AP, AP50, AP75).

JSON fields the bars read: ``table3`` (method number "1" / "2" / "3" → ``position_success``,
``attitude_success``, ``pose_success``, ``position_error_mm``, ``attitude_error_deg``, and ``sampling``:
image / box / contour), ``table4`` (patches → ``position_error_mm``, ``attitude_error_deg``,
``seconds``), ``grasp_success``, ``mask_ap``.

Held-out bins use seeds of their own; nothing in them was seen in training.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from binpick.bench.recipe_picks import bench_picks
from binpick.bench.scorers import ClassScorer
from binpick.collect.bin_captures import BinCaptureConfig, capture_bins
from binpick.control.jaw_grasp import closing_axis, plan_jaw_grasp
from binpick.perception.grasp_angles import angle_difference_rad
from binpick.perception.grasp_patches import sample_grasp_points
from binpick.perception.grasp_pose import surface_point
from binpick.pipeline.cache import cache_root
from binpick.recipes.registry import JAW_PARTS
from binpick.recipes.selfsup_grasp import (
    SelfSupGraspConfig,
    build_pipeline,
    grasp_sense,
)
from binpick.recipes.selfsup_models import onboard_selfsup
from binpick.stages.grasp_instances import GraspInstances, instance_masks
from binpick.wiring.camera_models import CameraModelsConfig, reporting, with_camera_models
from binpick.wiring.sim import jaw_cell_config, sim_workcell

__all__ = ["PAPER", "SelfSupGraspBenchConfig", "KnownGrasps", "known_good_grasps", "pose_errors",
           "table_rows", "run_selfsup_grasp_bench"]

Say = Callable[[str], None]

PAPER = {
    "table3": {"image": {"position_success": 0.4236, "position_error_mm": (12.77, 6.36), "attitude_success": 0.5006,
                         "attitude_error_deg": (21.97, 7.25), "pose_success": 0.2322},
               "box": {"position_success": 0.8830, "position_error_mm": (11.18, 6.12), "attitude_success": 0.5957,
                       "attitude_error_deg": (19.15, 6.49), "pose_success": 0.5106},
               "contour": {"position_success": 0.9737, "position_error_mm": (9.37, 5.27), "attitude_success": 0.5977,
                           "attitude_error_deg": (20.01, 6.61), "pose_success": 0.5827}},
    "table4": {50: (10.07, 20.14, 0.15), 100: (9.83, 20.61, 0.26), 200: (9.37, 20.01, 0.75),
               300: (9.51, 20.05, 1.01), 500: (9.53, 19.98, 1.44), 1000: (9.51, 19.82, 2.83)},
    "inference_s_200": 0.9, "gpu": "TITAN XP", "mask_ap": {"segm_ap": 0.364, "segm_ap50": 0.585, "bbox_ap": None},
    "failure": {"position_mm": 30.0, "attitude_deg": 20.0},
}
"""The paper's numbers (Tables 2–4; errors as (mean, sd); Table 4 as (position mm, attitude deg, s))."""

METHOD_NUMBER = {"image": 1, "box": 2, "contour": 3}


@dataclass(frozen=True)
class SelfSupGraspBenchConfig:
    """What the bench measures and how much.

    Attributes:
        parts: the jaw cell's parts.
        test_scenes, test_parts: held-out bins for Tables 3–4 and the parts in each.
        truth_trials: cell grasps per part that find its known-good grasps.
        near_mm: a known-good grasp this far beyond the nearest one still counts for the attitude.
        table3_patches, table4_patches: patch counts.
        position_fail_mm, attitude_fail_deg: the paper's failure thresholds.
        pick_episodes, pick_parts: the picking run (≥ 100 attempts: about 7 of 10 parts per bin are
            tried; the jaw cannot reach parts lying close along a wall).
        ap_bins: held-out bin captures for the mask AP.
        cornell_dir: a copy of the Cornell grasp dataset (``pcdNNNNr.png`` + ``pcdNNNNcpos.txt``); when
            given, the network is scored on it with the rectangle metric (method 1: the whole image).
        seed: held-out seeds derive from it.
        recipe: the recipe (onboarding included).
    """

    parts: tuple[str, ...] = JAW_PARTS
    test_scenes: int = 20
    test_parts: int = 6
    truth_trials: int = 60
    near_mm: float = 10.0
    table3_patches: int = 200
    table4_patches: tuple[int, ...] = (50, 100, 200, 300, 500, 1000)
    position_fail_mm: float = 30.0
    attitude_fail_deg: float = 20.0
    pick_episodes: int = 16
    pick_parts: int = 10
    ap_bins: int = 20
    cornell_dir: str | None = None
    seed: int = 7
    recipe: SelfSupGraspConfig = field(default_factory=SelfSupGraspConfig)
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)  # calibrated or the simulator's own

    @classmethod
    def quick(cls) -> SelfSupGraspBenchConfig:
        """Small captures, short training, few scenes: within 15 minutes on the 2-core CPU."""
        from binpick.collect.grasp_config import GraspAttemptConfig
        from binpick.recipes.selfsup_models import SelfSupOnboardingConfig
        from binpick.training.config import default_train_config
        from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig

        onb = SelfSupOnboardingConfig(
            bins=BinCaptureConfig(n_images=40, n_parts=(3, 10)), segmenter=MaskRCNNTrainConfig(epochs=6),
            attempts=GraspAttemptConfig(n_attempts=800), grasp=default_train_config("grasp", epochs=15))
        return cls(test_scenes=4, test_parts=5, truth_trials=30, table4_patches=(50, 200, 1000), pick_episodes=2,
                   pick_parts=5, ap_bins=6, recipe=SelfSupGraspConfig(onboarding=onb, loop=dataclasses.replace(
                       SelfSupGraspConfig().loop, max_attempts=15)))


# ----------------------------------------------------------------------------- known-good grasps and errors


@dataclass(frozen=True, eq=False)
class KnownGrasps:
    """Grasps the cell held for one part: ``points_m`` ``(K, 3)`` base frame, ``theta_rad`` ``(K,)`` image
    angles; ``tried``: trials run."""

    part_id: int
    points_m: np.ndarray
    theta_rad: np.ndarray
    tried: int


def known_good_grasps(cell, frame, ids: np.ndarray, part_id: int, trials: int, rng: np.random.Generator,
                      cfg) -> KnownGrasps:
    """Run ``trials`` grasps of ``part_id`` (random pixels of its true mask ``ids == part_id``, random
    angles) from the cell's current state, restored after each; keep those the grip check holds."""
    from binpick.cell.sim.staging import restore_state, save_state, teleport_tool
    from binpick.control.jaw_grasp import grasp_and_lift

    state = save_state(cell)
    floor = cell.config.bin.floor_thickness_m
    points, thetas, tried = [], [], 0
    for uv in sample_grasp_points("contour", trials, rng, ids.shape, mask=ids == part_id, margin_px=1):
        theta = float(rng.uniform(0.0, np.pi))
        point = surface_point(frame, uv)
        if point is None:
            continue
        restore_state(cell, state)
        grasp = plan_jaw_grasp(cell, point, frame.T_base_camera[:3, 2],
                               closing_axis(theta, uv, frame.intrinsics, frame.T_base_camera, point), floor, cfg)
        if grasp is None or teleport_tool(cell, grasp.T_pre) is None:
            continue
        tried += 1
        if grasp_and_lift(cell, grasp, cfg).success:
            points.append(point)
            thetas.append(theta)
    restore_state(cell, state)
    return KnownGrasps(part_id, np.array(points).reshape(-1, 3), np.array(thetas), tried)


def pose_errors(point_m: np.ndarray, theta_rad: float, known: KnownGrasps, near_mm: float) -> tuple[float, float]:
    """``(position mm, attitude deg)`` of a grasp against the known-good ones: the distance to the nearest,
    and the smallest angle difference (mod 180°) among those within that distance + ``near_mm``."""
    d_mm = 1e3 * np.linalg.norm(known.points_m - np.asarray(point_m, float), axis=1)
    pos = float(d_mm.min())
    near = d_mm <= pos + near_mm
    att = float(np.degrees(min(angle_difference_rad(theta_rad, t) for t in known.theta_rad[near])))
    return pos, att


def table_rows(errors: list[tuple[float, float]], position_fail_mm: float, attitude_fail_deg: float) -> dict:
    """Table 3's columns from ``(position mm, attitude deg)`` pairs."""
    if not errors:
        return {"n": 0}
    e = np.asarray(errors, float)
    pos_ok, att_ok = e[:, 0] <= position_fail_mm, e[:, 1] <= attitude_fail_deg
    return {"n": len(e), "position_success": float(pos_ok.mean()), "attitude_success": float(att_ok.mean()),
            "pose_success": float((pos_ok & att_ok).mean()), "position_error_mm": float(e[:, 0].mean()),
            "position_error_sd_mm": float(e[:, 0].std()), "attitude_error_deg": float(e[:, 1].mean()),
            "attitude_error_sd_deg": float(e[:, 1].std())}


# ----------------------------------------------------------------------------- the bench


def _targets(grasper: GraspInstances, frame, ids: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """``(true part id, segmented full-image mask)`` of each segmented instance that matches a true part
    at IoU ≥ 0.5."""
    found = instance_masks(grasper.segmenter, frame, grasper.bin, grasper.score_threshold, grasper.threads)
    out = []
    for mask, _inst in found:
        pids, counts = np.unique(ids[mask], return_counts=True)
        for pid, c in sorted(zip(pids, counts), key=lambda t: -t[1]):
            if pid == 0:
                continue
            truth = ids == pid
            if c / float(np.count_nonzero(truth | mask)) >= 0.5:
                out.append((int(pid), mask))
            break
    return out


def _grasp_of(grasper: GraspInstances, frame, mask: np.ndarray, method: str, n: int, rng) -> tuple:
    """The method's chosen ``(point_m, theta_rad, seconds)``; point None without depth."""
    from binpick.perception.grasp_scoring import choose_grasp

    ys, xs = np.nonzero(mask)
    box = np.array([xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1], float)
    region = {"image": None, "box": box, "contour": mask}[method]
    t0 = time.perf_counter()
    choice = choose_grasp(frame.rgb, region, method, n, rng, grasper.scorer)
    seconds = time.perf_counter() - t0
    return surface_point(frame, choice.uv_px, grasper.cmap), choice.theta_rad, seconds


def evaluate_tables(cfg: SelfSupGraspBenchConfig, models, say: Say, calibration: str | None = None) -> dict[str, Any]:
    """Tables 3 and 4 on ``cfg.test_scenes`` held-out bins (the cell reporting the camera models of
    ``calibration``, None: the simulator's own)."""
    from binpick.cell.sim.cell import SimCell

    cell = SimCell(dataclasses.replace(jaw_cell_config(parts=cfg.parts), n_parts=cfg.test_parts,
                                       calibration=calibration))
    grasper = grasp_sense(cell, models, cfg.recipe).perceive_stage
    t3: dict[str, list] = {m: [] for m in METHOD_NUMBER}
    t4: dict[int, list] = {n: [] for n in cfg.table4_patches}
    t4_s: dict[int, list] = {n: [] for n in cfg.table4_patches}
    targets = skipped = 0
    for k in range(cfg.test_scenes):
        seed = 3_000_000 + 1000 * cfg.seed + k
        cell.reset(seed)
        cell.home()
        frame = cell.capture("overhead")
        ids = cell.render_truth("overhead")["instances"]
        for pid, mask in _targets(grasper, frame, ids):
            rng = np.random.default_rng([cfg.seed, k, pid])
            known = known_good_grasps(cell, frame, ids, pid, cfg.truth_trials, rng, cfg.recipe.grasp)
            if not len(known.points_m):
                skipped += 1
                continue
            targets += 1
            for method in METHOD_NUMBER:
                point, theta, _ = _grasp_of(grasper, frame, mask, method, cfg.table3_patches, rng)
                t3[method].append(_errors_or_fail(point, theta, known, cfg))
            for n in cfg.table4_patches:
                point, theta, s = _grasp_of(grasper, frame, mask, "contour", n, rng)
                t4[n].append(_errors_or_fail(point, theta, known, cfg))
                t4_s[n].append(s)
        say(f"  tables 3–4: scene {k + 1}/{cfg.test_scenes}, {targets} parts scored")
    table3 = {str(METHOD_NUMBER[m]): {"sampling": m, **table_rows(e, cfg.position_fail_mm, cfg.attitude_fail_deg)}
              for m, e in t3.items()}
    table4 = {n: {**table_rows(t4[n], cfg.position_fail_mm, cfg.attitude_fail_deg),
                  "seconds": float(np.median(t4_s[n])) if t4_s[n] else None} for n in cfg.table4_patches}
    return {"table3": table3, "table4": table4, "table_targets": targets, "targets_without_known_grasp": skipped}


def _errors_or_fail(point, theta: float, known: KnownGrasps, cfg: SelfSupGraspBenchConfig) -> tuple[float, float]:
    """The errors, or a sure failure (inf) when the chosen pixel has no depth."""
    if point is None:
        return float("inf"), 90.0
    return pose_errors(point, theta, known, cfg.near_mm)


def _score_cornell(cfg: SelfSupGraspBenchConfig, models, say: Say) -> dict[str, Any]:
    """The rectangle metric of the grasp network on a Cornell folder (200 patches over the whole image)."""
    from binpick.models.predictor import Predictor
    from binpick.perception.cornell import score_cornell_folder
    from binpick.perception.grasp_scoring import choose_grasp

    scorer = Predictor.load(models.grasp, threads=cfg.recipe.threads)
    rng = np.random.default_rng(cfg.seed)

    def choose(rgb: np.ndarray) -> tuple[np.ndarray, float]:
        c = choose_grasp(rgb, None, "image", cfg.table3_patches, rng, scorer)
        return c.uv_px, c.theta_rad

    score = score_cornell_folder(Path(cfg.cornell_dir), choose)
    say(f"Cornell: {score.correct} of {score.images} images ({score.skipped} skipped)")
    return {"images": score.images, "correct": score.correct, "skipped": score.skipped, "accuracy": score.accuracy}


def run_selfsup_grasp_bench(cfg: SelfSupGraspBenchConfig, say: Say = lambda _m: None,
                            work_dir: Path | None = None, on_stage: Callable[[dict], None] | None = None) -> dict:
    """Every measurement of the module docstring; ``on_stage`` gets the partial result after each stage."""
    from binpick.models.storage import load_model
    from binpick.training.mask_ap_evaluation import evaluate_mask_ap

    t0 = time.perf_counter()
    stage = on_stage or (lambda _r: None)
    cell_cfg = with_camera_models(jaw_cell_config(parts=cfg.parts), cfg.cameras, say)
    work_cell = sim_workcell(cell_cfg)
    models = onboard_selfsup(work_cell, cfg.recipe.onboarding, cfg.parts, say)
    done = models.done
    res: dict[str, Any] = {"paper": PAPER, "config": dataclasses.asdict(cfg), "models": str(models.root),
                           "train_seconds": done["train_seconds"], "attempts": done["attempts"],
                           "training": {k: {"best": v.get("best"), "params": v.get("params"),
                                            "epochs_run": v.get("epochs_run")} for k, v in done["metrics"].items()}}
    work = Path(work_dir or cache_root() / "bench-selfsup-grasp")
    say(f"capturing {cfg.ap_bins} held-out bins for the mask AP")
    ap_dir = capture_bins(work / f"ap-{cfg.ap_bins}-seed{cfg.seed}", work_cell,
                          dataclasses.replace(cfg.recipe.onboarding.bins, n_images=cfg.ap_bins, seed=100 + cfg.seed), say)
    res["ap"] = evaluate_mask_ap(load_model(models.segmenter), ap_dir)
    res["mask_ap"] = res["ap"]["segm_ap"]  # COCO mask AP@[.5:.95]; box AP and AP50/75 in "ap"
    stage(res)
    say(f"tables 3–4 on {cfg.test_scenes} held-out bins")
    res.update(evaluate_tables(cfg, models, say, cell_cfg.calibration))
    stage(res)
    say(f"picking: {cfg.pick_episodes} bins × {cfg.pick_parts} parts")

    picks = bench_picks(cfg.parts, cfg.pick_parts, cfg.pick_episodes, 4000 + cfg.seed,
                        lambda c: build_pipeline(c, models, cfg.recipe),
                        prepare_cell=reporting(cell_cfg.calibration, lambda c: jaw_cell_config(c, cfg.parts)),
                        observers=lambda c: [ClassScorer(c, models.class_of_part)])
    res["picks"] = {k: v for k, v in picks.items() if k != "records"}
    res["pick_records"] = picks["records"]
    res["grasp_success"] = picks.get("success_rate")
    res["stop_reasons"] = {"bins": picks["episodes"], "by_reason": picks["stop_reasons"]}
    res["inference_s_200"] = (res["table4"].get(200) or {}).get("seconds")
    if cfg.cornell_dir:
        res["cornell"] = _score_cornell(cfg, models, say)
    res["seconds"] = time.perf_counter() - t0
    return res

