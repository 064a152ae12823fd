"""Recipe ``two-level`` (seed 000): CFN on the overhead image, U-Net on the wrist pair, stereo servo."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.control.two_level import CycleResult, TwoLevelConfig, TwoLevelController, run_cycles
from binpick.models.predictor import Predictor
from binpick.perception.networks import cfn_locator, unet_segmenter
from binpick.recipes.onboarding import ModelSet, OnboardingConfig
from binpick.recipes.run_report import bin_empty, finish_report

__all__ = ["TwoLevelRecipeConfig", "build_controller", "run_two_level", "part_centres", "nearest_part"]


@dataclass(frozen=True)
class TwoLevelRecipeConfig:
    controller: TwoLevelConfig = field(default_factory=TwoLevelConfig)
    onboarding: OnboardingConfig = field(default_factory=OnboardingConfig)
    threads: int = 1  # inference threads per network
    # Brighten dark wrist images to the strong-light photos' level before segmenting. Off: measured in
    # weak light it did not make the parts segmentable (the bin stays dark beside the lit floor).
    auto_exposure: bool = False
    max_attempts: int = 200
    max_idle_cycles: int = 4  # stop after this many cycles in a row without a pick


def build_controller(cell: Cell, models: ModelSet, cfg: TwoLevelRecipeConfig) -> TwoLevelController:
    """The controller on ONNX Runtime sessions of the two trained networks."""
    locate = cfn_locator(Predictor.load(models.locator, threads=cfg.threads))
    wrist_bg = cv2.imread(str(models.photos / "backgrounds" / "wrist_left" / "strong.png"), cv2.IMREAD_COLOR)
    exposure = float(wrist_bg.mean()) if wrist_bg is not None and cfg.auto_exposure else None
    segment = unet_segmenter(Predictor.load(models.segmenter, threads=cfg.threads), _loss_alpha(models.segmenter),
                             exposure)
    bg = cv2.imread(str(models.overhead_background), cv2.IMREAD_COLOR)
    return TwoLevelController(cell, locate, segment, cfg.controller, None if bg is None else bg[..., ::-1].copy())


def _loss_alpha(model_dir: Path) -> float | None:
    """The balanced loss's α the segmenter was trained with (``train_config.json``), if recorded."""
    try:
        return float(json.loads((model_dir / "train_config.json").read_text())["extras"]["alpha"])
    except (OSError, KeyError, TypeError, ValueError):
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
    _, err_mm = nearest_part(centres, r.first_level.point_base_m if r.first_level else None)
    picked_id, _ = nearest_part(centres, r.estimate.point_base_m if r.estimate is not None else None)
    tilt = float(np.degrees(np.arccos(np.clip(r.estimate.normal_base[2], -1, 1)))) if r.estimate else 0.0
    return AttemptRecord(
        attempt=n, part_id=picked_id, part_name=names.get(picked_id, "?") if picked_id else "?",
        success=r.success, reason=r.reason, tilt_deg=tilt,
        sim_s=cell.time_s() - clock["sim"], wall_s=time.perf_counter() - clock["wall"],
        iterations=r.iterations, relocations=r.relocations,
        first_level_error_mm=err_mm, first_level_s=r.first_level_s)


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
