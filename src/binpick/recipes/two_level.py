"""Recipe ``two-level`` (seed 000): CFN on the overhead image, U-Net on the wrist pair, stereo servo."""

from __future__ import annotations

import dataclasses
import functools
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from binpick.calibration.storage import load_intrinsics
from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.control.two_level import CycleResult, TwoLevelConfig, TwoLevelController, run_cycles, tilt_deg
from binpick.errors import ConfigError
from binpick.models.predictor import Predictor
from binpick.perception.networks import cfn_locator, unet_segmenter
from binpick.perception.part_look import PartLook, chromaticity, shape_references
from binpick.recipes.onboarding import ModelSet, OnboardingConfig
from binpick.recipes.run_report import bin_empty, finish_report
from binpick.synth.photo_folder import load_photo_folder, part_mask, part_pixels, part_silhouette_areas_m2

__all__ = ["TwoLevelRecipeConfig", "build_controller", "operating_threshold", "part_look", "part_height",
           "working_plane_z", "run_two_level", "part_centres", "nearest_part"]


@dataclass(frozen=True)
class TwoLevelRecipeConfig:
    controller: TwoLevelConfig = field(default_factory=TwoLevelConfig)
    onboarding: OnboardingConfig = field(default_factory=OnboardingConfig)
    threads: int = 1  # inference threads per network
    max_attempts: int = 200
    max_idle_cycles: int = 4  # stop after this many cycles in a row without a pick


def build_controller(cell: Cell, models: ModelSet, cfg: TwoLevelRecipeConfig) -> TwoLevelController:
    """The controller on ONNX Runtime sessions of the two trained networks."""
    locate = cfn_locator(Predictor.load(models.locator, threads=cfg.threads))
    segment = unet_segmenter(Predictor.load(models.segmenter, threads=cfg.threads),
                             operating_threshold(models.segmenter))
    bg = cv2.imread(str(models.overhead_background), cv2.IMREAD_COLOR)
    ctl_cfg = cfg.controller
    if ctl_cfg.plane_z_m is None or ctl_cfg.min_part_z_m is None:
        floor_z, height = part_height(models.photos)
        ctl_cfg = dataclasses.replace(
            ctl_cfg, plane_z_m=floor_z + height if ctl_cfg.plane_z_m is None else ctl_cfg.plane_z_m,
            min_part_z_m=floor_z + height / 2 if ctl_cfg.min_part_z_m is None else ctl_cfg.min_part_z_m)
    return TwoLevelController(cell, locate, segment, ctl_cfg, None if bg is None else bg[..., ::-1].copy(),
                              part_look(models))


def working_plane_z(photos: Path) -> float:
    """The first level's plane: the bin floor plus the tallest part's height lying flat (``manifest.json``)."""
    floor_z, height = part_height(photos)
    return floor_z + height


def part_height(photos: Path) -> tuple[float, float]:
    """``(bin floor z, tallest part's height lying flat)`` in metres, from the photo session's ``manifest.json``."""
    manifest = photos / "manifest.json"
    try:
        m = json.loads(manifest.read_text())
        return float(m["bin_floor_z_m"]), max(float(h) for h in m["part_height_m"].values())
    except (OSError, KeyError, TypeError, ValueError):
        raise ConfigError(f"{manifest} gives no bin_floor_z_m and part_height_m (the part's height above the "
                          "floor, lying flat, metres): add them, or set the plane with "
                          "--set controller.plane_z_m=<metres above the robot base>") from None


def part_look(models: ModelSet) -> PartLook:
    """The part's silhouette areas (m², the wrist photos the segmenter was trained from), colour and shapes
    (the overhead photos): what both levels accept as the part."""
    return _part_look(models.photos, models.wrist_calibration, models.overhead_calibration)


@functools.lru_cache(maxsize=8)
def _part_look(photos: Path, wrist_calibration: Path, overhead_calibration: Path) -> PartLook:
    # Reading and cutting out the photo folder takes about a second; a bench builds a controller per bin.
    # A finished photo session is never rewritten (another configuration is another folder).
    wrist = load_photo_folder(photos, 2, load_intrinsics(wrist_calibration))
    overhead = load_photo_folder(photos, 1, load_intrinsics(overhead_calibration))
    masks = [part_mask(spec) for spec in overhead.parts]
    return PartLook(part_silhouette_areas_m2(wrist), chromaticity(part_pixels(overhead)), shape_references(masks))


def operating_threshold(model_dir: Path) -> float | None:
    """The segmenter's cut on its raw output: chosen on validation (``metrics.json``), else the balanced
    loss's α it was trained with (``train_config.json``), else None."""
    for name, keys in (("metrics.json", ("best", "val_threshold")), ("train_config.json", ("extras", "alpha"))):
        try:
            value = json.loads((model_dir / name).read_text())
            for k in keys:
                value = value[k]
            return float(value)
        except (OSError, KeyError, TypeError, ValueError):
            continue
    return None


def run_two_level(cell: Cell, truth: GroundTruthSource, models: ModelSet, cfg: TwoLevelRecipeConfig,
                  on_attempt: Callable[[AttemptRecord], None] | None = None) -> PickRunReport:
    """Empty the bin with the recipe; ``truth`` only scores (first-level error, what is left)."""
    controller = build_controller(cell, models, cfg)
    names = {p.id: p.name for p in truth.part_states()}
    records: list[AttemptRecord] = []
    clock = {"wall": time.perf_counter(), "sim": cell.time_s(), "centres": part_centres(truth)}

    def on_cycle(r: CycleResult) -> None:
        if r.attempted:
            records.append(_record(len(records) + 1, r, names, clock, cell))
            if on_attempt:
                on_attempt(records[-1])
        clock.update(wall=time.perf_counter(), sim=cell.time_s(), centres=part_centres(truth))

    cycles = run_cycles(controller, lambda: bin_empty(truth), cfg.max_attempts, cfg.max_idle_cycles, on_cycle)
    stop = next((c.reason for c in reversed(cycles) if not c.success), "attempt budget spent")
    return finish_report(cell, truth, records, stop)


def _record(n: int, r: CycleResult, names: dict[int, str], clock: dict, cell: Cell) -> AttemptRecord:
    centres = clock["centres"]
    fix = r.first_level
    _, err_mm = nearest_part(centres, fix.point_base_m if fix else None)
    _, cfn_mm = nearest_part(centres, fix.cfn_answer_base_m if fix else None)
    picked_id, _ = nearest_part(centres, r.estimate.point_base_m if r.estimate is not None else None)
    tilt = tilt_deg(r.estimate) if r.estimate is not None else 0.0
    return AttemptRecord(
        attempt=n, part_id=picked_id, part_name=names.get(picked_id, "?") if picked_id else "?",
        success=r.success, reason=r.reason, tilt_deg=tilt,
        sim_s=cell.time_s() - clock["sim"], wall_s=time.perf_counter() - clock["wall"],
        iterations=r.iterations, relocations=r.relocations,
        first_level_error_mm=err_mm, cfn_error_mm=cfn_mm, first_level_s=r.first_level_s)


def part_centres(truth: GroundTruthSource) -> dict[int, np.ndarray]:
    """Centre (xy of the bounding box, base frame, metres) of every part in the bin."""
    out = {}
    for p in truth.part_states():
        if p.status == "in_bin":
            pts = truth.part_surface_points(p.id)
            out[p.id] = (pts[:, :2].min(axis=0) + pts[:, :2].max(axis=0)) / 2
    return out


def nearest_part(centres: dict[int, np.ndarray], point: np.ndarray | None) -> tuple[int | None, float | None]:
    """The part whose centre is nearest to ``point`` (xy) and that distance in mm; (None, None) without one."""
    if point is None or not centres:
        return None, None
    pid = min(centres, key=lambda i: float(np.linalg.norm(centres[i] - point[:2])))
    return pid, float(np.linalg.norm(centres[pid] - point[:2])) * 1000
