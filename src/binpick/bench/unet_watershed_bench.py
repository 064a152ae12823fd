"""``binpick bench unet-watershed``: seed 002's measurements reproduced in the cell.

* Mean IoU of the 5-class U-Net on its validation split (paper: 83.3 %) and on
  held-out bins (``miou_test``).
* Table 2: instance F1 of U-Net + distance transform + watershed on the held-out
  bins (paper: 0.95 over 6 images).
* Pick-point error against the same rule on the true mask and depth, pick success
  and sorting accuracy over the picking episodes.
* How IoU and F1 change with 20, 40, 74 and 300 training images (every size trains
  for the same number of optimiser steps as 74 images × the default epochs; half
  as many in the quick configuration, :meth:`UNetWatershedBenchConfig.quick`).

Held-out bins are captured with another capture seed than the training bins; the
picking episodes use seeds of their own.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch

from binpick.bench.recipe_picks import bench_picks
from binpick.bench.scorers import UNetScorer
from binpick.bench.stop_detection import StopBenchConfig, measure_stops
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.bin_captures import capture_bins
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError
from binpick.models.predictor import Predictor
from binpick.perception.instance_f1 import f1_score, match_instances
from binpick.perception.networks import unet_classes
from binpick.perception.watershed_instances import WatershedConfig, split_instances
from binpick.pipeline.cache import cache_root
from binpick.recipes.unet_models import UNetModel, onboard_unet
from binpick.recipes.unet_watershed import UNetWatershedConfig, build_pipeline
from binpick.training.data import read_index
from binpick.training.tasks import segmenter_metrics
from binpick.wiring.camera_models import CameraModelsConfig, reporting, with_camera_models
from binpick.wiring.sim import sim_workcell

__all__ = ["UNetWatershedBenchConfig", "run_unet_watershed_bench", "evaluate_on_bins", "PAPER"]

Say = Callable[[str], None]

PAPER = {"miou_val": 0.833, "instance_f1": 0.95, "train_images": 74, "input": "656×656", "params": 1_941_173,
         "epochs": 120}


@dataclass(frozen=True)
class UNetWatershedBenchConfig:
    parts: tuple[str, ...] = ("cuboid", "octagonal_prism")
    train_sizes: tuple[int, ...] = (20, 40, 74, 300)
    other_size_steps: float = 1.0  # Adam steps of the other sizes, as a share of the recipe model's
    test_bins: int = 20  # held-out captures (capture seed ``test_seed``)
    test_seed: int = 1
    min_gt_area_px: int = 300  # true instances smaller than this (slivers under other parts) are not counted
    pick_episodes: int = 9
    pick_parts: int = 12  # 9 × 12 = 108 attempts at least
    seed: int = 2000  # picking scenes are seeded from here
    stops: StopBenchConfig = field(default_factory=StopBenchConfig)  # bins run to the recipe's own stop
    recipe: UNetWatershedConfig = field(default_factory=UNetWatershedConfig)
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)  # calibrated or the simulator's own

    @classmethod
    def quick(cls) -> UNetWatershedBenchConfig:
        """Within 15 minutes from an empty cache: the U-Net at 288×224 (half the training time of the
        default 384×304), 20 bins at half the steps, 8 held-out bins, 2 picking bins."""
        from binpick.recipes.unet_models import UNetOnboardingConfig
        from binpick.training.config import default_train_config

        onb = UNetOnboardingConfig(train=default_train_config("unet", input_size=(288, 224)))
        return cls(train_sizes=(20, 74), other_size_steps=0.5, test_bins=8, pick_episodes=2, pick_parts=10,
                   stops=StopBenchConfig(bins=6), recipe=UNetWatershedConfig(onboarding=onb))


def run_unet_watershed_bench(cfg: UNetWatershedBenchConfig, say: Say = lambda _m: None,
                             work_dir: Path | None = None, on_stage: Callable[[dict], None] | None = None) -> dict:
    """Every measurement of the module docstring; ``on_stage`` gets the partial result after the
    recipe's model is scored and after the picks (the training-size curve comes last)."""
    t0 = time.perf_counter()
    cell_cfg = with_camera_models(SimCellConfig(parts=cfg.parts), cfg.cameras, say)
    prep = reporting(cell_cfg.calibration)
    onb = cfg.recipe.onboarding
    cell = sim_workcell(cell_cfg)
    model = onboard_unet(cell, onb, cfg.parts, say)
    work = Path(work_dir or cache_root() / "bench-unet-watershed")
    test = capture_bins(work / f"test-{cfg.test_bins}-seed{cfg.test_seed}", cell,
                        dataclasses.replace(onb.capture, n_images=cfg.test_bins, seed=cfg.test_seed), say)
    say(f"evaluating the recipe's U-Net ({onb.capture.n_images} training bins) on {cfg.test_bins} held-out bins")
    main_eval = evaluate_on_bins(model.model, test, cfg.recipe.watershed, cfg.min_gt_area_px)
    train_metrics = json.loads((model.model / "metrics.json").read_text())
    res = {"miou_val": train_metrics["best"]["val_mean_iou"], "miou_test": main_eval["miou"],
           "instance_f1": main_eval["instance_f1"], "test": main_eval,
           "training": {"params": train_metrics["params"], "input_shape": train_metrics["input_shape"],
                        "epochs_run": train_metrics["epochs_run"], "train_seconds": train_metrics["train_seconds"],
                        "n_train": train_metrics["n_train"], "n_val": train_metrics["n_val"]},
           "paper": PAPER, "config": dataclasses.asdict(cfg), "by_train_size": {}}
    stage = on_stage or (lambda _r: None)
    stage(res)
    say(f"picking: {cfg.pick_episodes} bins × {cfg.pick_parts} parts")
    picks = bench_picks(cfg.parts, cfg.pick_parts, cfg.pick_episodes, cfg.seed,
                        lambda c: build_pipeline(c, model, cfg.recipe), prepare_cell=prep,
                        observers=lambda c: [UNetScorer(c, model.class_of_part, cfg.recipe.points)])
    res.update(pick_point_error_mm=picks["pick_point_error_mm_mean"], success_rate=picks["success_rate"],
               class_accuracy=picks["class_accuracy"], picks={k: v for k, v in picks.items() if k != "records"})
    stage(res)
    say(f"stop decisions: {cfg.stops.bins} bins run to the recipe's own stop")
    if cfg.stops.parts and set(cfg.stops.parts) != set(cfg.parts):
        raise ConfigError(f"the stop bins' parts {cfg.stops.parts} must be the U-Net's classes {cfg.parts}")
    res["stop_reasons"] = measure_stops(cfg.parts, lambda c: build_pipeline(c, model, cfg.recipe), cfg.stops,
                                        prepare_cell=prep, say=say)
    stage(res)
    res["by_train_size"] = _by_train_size(cfg, cell, model, test, work, say)
    res["seconds"] = time.perf_counter() - t0
    return res


def evaluate_on_bins(model_dir: Path, bins_dir: Path, wcfg: WatershedConfig, min_gt_area_px: int,
                     threads: int = 2) -> dict:
    """Mean IoU (over the whole set) and mean per-image instance F1 (Table 2) of a U-Net on labelled bins."""
    index = read_index(bins_dir)
    n_obj = int(index.manifest["n_object_classes"])
    classify = unet_classes(Predictor.load(model_dir, threads=threads))
    preds, truths, rows = [], [], []
    for label in index.labels:
        rgb = cv2.imread(str(bins_dir / label["file"]), cv2.IMREAD_COLOR)[..., ::-1].copy()
        mask = cv2.imread(str(bins_dir / label["mask"]), cv2.IMREAD_UNCHANGED)
        gt = cv2.imread(str(bins_dir / label["instances"]), cv2.IMREAD_UNCHANGED).astype(np.int32)
        class_map = classify(rgb)
        labels, _ = split_instances(class_map, range(1, n_obj + 1), range(n_obj + 1, 2 * n_obj + 1), wcfg)
        ids, areas = np.unique(gt[gt > 0], return_counts=True)
        ignore = {int(i) for i, a in zip(ids, areas) if a < min_gt_area_px}
        tp, fp, fn = match_instances(labels, gt, gt_ignore=ignore)
        rows.append({"file": label["file"], "tp": tp, "fp": fp, "fn": fn, "f1": f1_score(tp, fp, fn)})
        preds.append(torch.from_numpy(class_map))
        truths.append(torch.from_numpy(mask))
    seg = segmenter_metrics(torch.stack(preds), torch.stack(truths), None)
    return {"miou": seg["mean_iou"], "foreground_iou": seg["foreground_iou"],
            "instance_f1": float(np.mean([r["f1"] for r in rows])), "images": rows}


def _by_train_size(cfg: UNetWatershedBenchConfig, cell: Workcell, model: UNetModel, test: Path,
                   work: Path, say: Say) -> dict:
    """``{n: {miou, instance_f1, …}}``: U-Nets trained on the first n captured bins, same steps each."""
    from binpick.atomic_io import write_json_atomic
    from binpick.training.trainer import train_model

    onb = cfg.recipe.onboarding
    n_recipe = onb.capture.n_images
    out: dict[str, dict] = {}
    pool = None
    for n in cfg.train_sizes:
        if n == n_recipe:
            model_dir = model.model
        else:
            if pool is None:
                top = max(cfg.train_sizes)
                pool = capture_bins(work / f"train-{top}-seed{onb.capture.seed}", cell,
                                    dataclasses.replace(onb.capture, n_images=top), say)
            epochs = max(1, round(onb.train.epochs * cfg.other_size_steps * n_recipe / n))
            model_dir = work / f"unet-{n}-e{epochs}"
            if not (model_dir / "done.json").is_file():
                say(f"training a U-Net on {n} bins ({epochs} epochs: {cfg.other_size_steps:g} × the steps of "
                    f"{n_recipe} bins × {onb.train.epochs} epochs)")
                train_cfg = dataclasses.replace(onb.train, epochs=epochs, max_samples=n)
                train_model("unet", pool, model_dir, train_cfg, progress=True)
                write_json_atomic(model_dir / "done.json", {"n": n, "epochs": epochs})
        ev = evaluate_on_bins(model_dir, test, cfg.recipe.watershed, cfg.min_gt_area_px)
        metrics = json.loads((model_dir / "metrics.json").read_text())
        out[str(n)] = {"miou": ev["miou"], "instance_f1": ev["instance_f1"],
                       "miou_val": metrics["best"]["val_mean_iou"], "epochs": metrics["epochs_run"],
                       "train_seconds": metrics["train_seconds"]}
        say(f"  {n} bins: test mIoU {ev['miou']:.3f}, instance F1 {ev['instance_f1']:.3f}")
    return out
