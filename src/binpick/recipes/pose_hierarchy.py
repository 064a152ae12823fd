"""Recipe ``pose-hierarchy`` (seed 001): HOG detection, pose CNNs, occlusion CNN, select/pick/align.

As stages: :class:`~binpick.stages.pose_scan.PoseScan` (sense: the scan views, detection, pose
estimation, the occluded dropped; the highest first) → :class:`~binpick.stages.pose_align.UpsideDown`
→ :class:`~binpick.stages.pose_align.PoseAlign` (Alg 3 and 5) → :class:`~binpick.stages.suction.SuctionPick`,
up to three tries per selected part (Alg 4). Spots found upside down, unreachable or lost are not
selected again for 20 cycles (within 4 cm); the run stops when the scan finds nothing and the bin
matches its empty reference, or after five cycles in a row without a pick.

Onboarding: :mod:`binpick.recipes.pose_hierarchy_models`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Cell, Frame
from binpick.control.pose_hierarchy import PoseHierarchyConfig
from binpick.control.pose_steps import Detect, Estimate, Occlusion
from binpick.errors import ConfigError
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.perception.hog_detector import HogDetector
from binpick.perception.pose_estimate import PoseEstimate, PoseEstimator
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.recipes.empty_reference import empty_check
from binpick.recipes.pose_hierarchy_models import (
    PoseHierarchyModels,
    PoseHierarchyOnboardingConfig,
)
from binpick.stages.pose_align import PoseAlign, UpsideDown
from binpick.stages.pose_scan import PoseDetections, PoseScan
from binpick.stages.suction import SuctionPick

__all__ = ["PoseHierarchyRecipeConfig", "hog_detect", "cnn_estimate", "cnn_occlusion", "build_pipeline",
           "perception_callables"]


def _default_loop() -> LoopConfig:
    return LoopConfig(max_attempts=200, max_idle_cycles=5, max_blind_cycles=1, candidates_per_look=1,
                      tries_per_candidate=3,
                      avoid=AvoidConfig(radius_m=0.04, cycles=20, policy="drop", reasons=("unreachable", "lost",
                                                                                        "upside_down")))


@dataclass(frozen=True)
class PoseHierarchyRecipeConfig:
    controller: PoseHierarchyConfig = field(default_factory=PoseHierarchyConfig)
    onboarding: PoseHierarchyOnboardingConfig = field(default_factory=PoseHierarchyOnboardingConfig)
    threads: int = 1  # inference threads per network
    tta: bool = True  # average the pose CNNs over the 8 patch symmetries (PoseEstimator.predict_patches)
    # Alg 4's three tries per part (loop.tries_per_candidate); a spot found upside down or unreachable, or
    # lost in the last try, is not selected again for 20 cycles within 4 cm; a part whose grasps failed may
    # be selected again at once (it has often moved into a steadier pose, §6.3).
    loop: LoopConfig = field(default_factory=_default_loop)
    empty: EmptyBinConfig = field(default_factory=EmptyBinConfig)



# ----------------------------------------------------------------------------- perception on the models


def hog_detect(detector: HogDetector) -> Detect:
    """The controller's ``detect``: HOG sliding-window boxes of the frame, made square (as the CNNs' patches)."""
    from binpick.perception.hog_detector import detect
    from binpick.perception.pose_estimate import square_box

    def run(frame: Frame) -> np.ndarray:
        return np.array([square_box(b) for b in detect(detector, frame.rgb).boxes]).reshape(-1, 4)

    return run


def cnn_estimate(estimator: PoseEstimator) -> Estimate:
    """The controller's ``estimate``: the normal and position CNNs; None for a box whose outputs give no
    pose (k_d ≤ 0: the patch shows no part)."""

    def one(frame: Frame, box: np.ndarray) -> PoseEstimate | None:
        try:
            return estimator.estimate(frame.rgb, box[None], frame.intrinsics, frame.T_base_camera)[0]
        except ValueError:
            return None

    def run(frame: Frame, boxes: np.ndarray) -> list[PoseEstimate | None]:
        try:
            return list(estimator.estimate(frame.rgb, boxes, frame.intrinsics, frame.T_base_camera))
        except ValueError:  # one bad box: the others one by one
            return [one(frame, b) for b in np.asarray(boxes).reshape(-1, 4)]

    return run


def cnn_occlusion(predictor) -> Occlusion:
    """The controller's ``occlusion``: the occlusion CNN on the pair patch (A on the left), its top class."""
    from binpick.perception.occlusion_pairs import OCCLUSION_LABELS, pair_patch

    size = (predictor.input_size or (32, 32))[0]

    def run(frame: Frame, box_a: np.ndarray, box_b: np.ndarray) -> str:
        scores = predictor(predictor.prepare([pair_patch(frame.rgb, box_a, box_b, size)]))
        return OCCLUSION_LABELS[int(np.argmax(np.asarray(scores).reshape(-1)))]

    return run


def perception_callables(models: PoseHierarchyModels, cfg: PoseHierarchyRecipeConfig) -> dict[str, object]:
    """``detect``, ``estimate`` and ``occlusion`` on the onboarded models."""
    from binpick.models.predictor import Predictor
    from binpick.perception.hog_detector import load_detector

    return {"detect": hog_detect(load_detector(models.detector)),
            "estimate": cnn_estimate(PoseEstimator.load(models.normal, models.position, threads=cfg.threads,
                                                        tta=cfg.tta)),
            "occlusion": cnn_occlusion(Predictor.load(models.occlusion, threads=cfg.threads))}


def build_pipeline(cell: Cell, models: PoseHierarchyModels | None, cfg: PoseHierarchyRecipeConfig,
                   detect: Detect | None = None, estimate: Estimate | None = None,
                   occlusion: Occlusion | None = None) -> Pipeline:
    """The recipe on the onboarded models; any of ``detect``, ``estimate``, ``occlusion`` replaces its model
    (``models`` may be None when all three are given: tests and the bench's truth perception)."""
    if models is None and None in (detect, estimate, occlusion):
        raise ConfigError("the pose-hierarchy pipeline needs the onboarded models unless detect, estimate and "
                          "occlusion are all given")
    eyes = perception_callables(models, cfg) if models is not None and None in (detect, estimate, occlusion) else {}
    detect = detect or eyes["detect"]
    estimate = estimate or eyes["estimate"]
    occlusion = occlusion or eyes["occlusion"]
    ctl = cfg.controller
    T_tool_camera = cell.describe().camera(ctl.camera).T_mount_camera
    scan = PoseScan(PoseDetections(detect, estimate, occlusion, ctl), T_tool_camera, ctl)
    stages = (UpsideDown(ctl.upside_down_max_z), PoseAlign(detect, estimate, occlusion, T_tool_camera, ctl))
    return Pipeline("pose-hierarchy", scan, SuctionPick(ctl.pick, after_failure="lift"), stages,
                    empty_check(cell, None if models is None else models.empty_reference, cfg.empty), cfg.loop)
