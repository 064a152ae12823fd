"""Recipe ``pose-hierarchy`` (seed 001): HOG detection, pose CNNs, occlusion CNN, select/pick/align controller.

Onboarding (:func:`onboard_pose_hierarchy`, cached under
``cache_root() / "pose-hierarchy" / <key>``, the key a digest of the part's
identity, the cell's cameras, bin and tool, and every configuration below):

1. detector samples in cluttered bins → the HOG + linear SVM detector (hard
   negatives mined), precision and recall on the held-out last scenes;
2. the pose dataset (1,726 shots of one part, flat or inclined up to 29°, the
   camera tilted up to 45°) → the normal CNN and the position CNN;
3. the occlusion dataset (close pairs in cluttered bins, labelled from the
   cell's occlusion relations) → the occlusion CNN;

each CNN through the shared trainer (``binpick train normal|position|occlusion``).
Every step resumes; ``done.json`` is written last.

Running (:func:`run_pose_hierarchy`): :class:`~binpick.control.pose_hierarchy.PoseHierarchyController`
on the trained models until the bin is empty or the controller finds nothing; the
ground truth only scores (which part each attempt was at, its true tilt) and says
what was left.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_json_atomic
from binpick.cell.interface import Cell, Frame
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.truth import GroundTruthSource
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.control.pose_hierarchy import (
    Detect,
    Estimate,
    Occlusion,
    PoseCycleResult,
    PoseHierarchyConfig,
    PoseHierarchyController,
    Selection,
)
from binpick.errors import ConfigError
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.hog_detector import HogConfig, HogDetector
from binpick.perception.pose_estimate import PoseEstimate, PoseEstimator
from binpick.recipes.onboarding import cache_root, every, part_identity
from binpick.recipes.run_report import bin_empty, finish_report
from binpick.synth.pose_captures import PoseCaptureConfig, grasp_point_part
from binpick.synth.scan_captures import DetectorCaptureConfig, OcclusionCaptureConfig
from binpick.training.config import TrainConfig, default_train_config

__all__ = [
    "CNN_KINDS", "PoseHierarchyOnboardingConfig", "PoseHierarchyRecipeConfig", "PoseHierarchyModels",
    "pose_hierarchy_key", "onboard_pose_hierarchy", "hog_detect", "cnn_estimate", "cnn_occlusion",
    "build_controller", "run_pose_hierarchy", "top_face_centres", "nearest_part",
]

Say = Callable[[str], None]
CNN_KINDS = ("normal", "position", "occlusion")


@dataclass(frozen=True)
class PoseHierarchyOnboardingConfig:
    """How the detector and the three CNNs are made (all of it goes into the cache key).

    ``detector_test_scenes``: the last scenes of the detector capture, held out for precision/recall.
    The HOG search stops at 224-px windows: the part's box is about 180 px at the closest distance the
    pose captures use (0.25 m), 150 px at the aligned view, 75 px at the scan.
    """

    detector_capture: DetectorCaptureConfig = field(default_factory=DetectorCaptureConfig)
    detector_test_scenes: int = 6
    hog: HogConfig = field(default_factory=lambda: HogConfig(max_window_px=224.0))
    pose_capture: PoseCaptureConfig = field(default_factory=PoseCaptureConfig)
    occlusion_capture: OcclusionCaptureConfig = field(default_factory=OcclusionCaptureConfig)
    normal: TrainConfig = field(default_factory=lambda: default_train_config("normal"))
    position: TrainConfig = field(default_factory=lambda: default_train_config("position"))
    occlusion: TrainConfig = field(default_factory=lambda: default_train_config("occlusion"))

    def __post_init__(self) -> None:
        n = self.detector_capture.n_scenes
        if not 0 < self.detector_test_scenes < n:
            raise ConfigError(f"detector_test_scenes must be in 1..{n - 1} (the detector capture has {n} scenes and "
                              f"needs some to train on), got {self.detector_test_scenes}")


@dataclass(frozen=True)
class PoseHierarchyRecipeConfig:
    controller: PoseHierarchyConfig = field(default_factory=PoseHierarchyConfig)
    onboarding: PoseHierarchyOnboardingConfig = field(default_factory=PoseHierarchyOnboardingConfig)
    threads: int = 1  # inference threads per network
    tta: bool = True  # average the pose CNNs over the 8 patch symmetries (PoseEstimator.predict_patches)
    max_attempts: int = 200
    max_idle_cycles: int = 5  # stop after this many cycles in a row without a pick


@dataclass(frozen=True)
class PoseHierarchyModels:
    """The onboarded files of one part: the detector, the three model folders and their datasets."""

    root: Path

    @property
    def detector(self) -> Path:
        return self.root / "detector.json"

    @property
    def detector_metrics(self) -> Path:
        return self.root / "detector-metrics.json"

    @property
    def normal(self) -> Path:
        return self.root / "normal"

    @property
    def position(self) -> Path:
        return self.root / "position"

    @property
    def occlusion(self) -> Path:
        return self.root / "occlusion"

    @property
    def detector_data(self) -> Path:
        return self.root / "detector-samples"

    @property
    def pose_data(self) -> Path:
        return self.root / "pose-captures"

    @property
    def occlusion_data(self) -> Path:
        return self.root / "occlusion-captures"

    def model_dir(self, kind: str) -> Path:
        """The folder of CNN ``kind`` (one of :data:`CNN_KINDS`)."""
        if kind not in CNN_KINDS:
            from binpick.errors import UnknownNameError

            raise UnknownNameError("pose-hierarchy model", kind, CNN_KINDS)
        return self.root / kind

    def data_dir(self, kind: str) -> Path:
        """The dataset CNN ``kind`` trains on."""
        return self.occlusion_data if kind == "occlusion" else self.pose_data

    @property
    def done(self) -> dict:
        """``done.json``: the part, the onboarding config, every model's metrics and training seconds."""
        return json.loads((self.root / "done.json").read_text())


def _part_of(cell_cfg: SimCellConfig) -> str:
    if len(cell_cfg.parts) != 1:
        raise ConfigError(f"recipe pose-hierarchy learns one part (the thesis: a rotationally symmetric bracket), got "
                          f"{len(cell_cfg.parts)}: give one --part (default octagonal_prism)")
    return cell_cfg.parts[0]


def pose_hierarchy_key(cell_cfg: SimCellConfig, cfg: PoseHierarchyOnboardingConfig) -> str:
    """Hex digest of what the captures and the models depend on."""
    cell = cell_cfg.to_dict()
    record = {"version": __version__, "part": part_identity(_part_of(cell_cfg)), "cameras": cell["cameras"],
              "bin": cell["bin"], "tool": cell_cfg.tool.identity(), "onboarding": dataclasses.asdict(cfg)}
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def onboard_pose_hierarchy(cell_cfg: SimCellConfig, cfg: PoseHierarchyOnboardingConfig, say: Say = lambda _m: None,
                           root: Path | None = None) -> PoseHierarchyModels:
    """The detector and CNNs of ``cell_cfg``'s one part: from the cache, or captured and trained now (resumable)."""
    from binpick.synth.pose_captures import capture_pose_dataset
    from binpick.synth.scan_captures import capture_occlusion_dataset
    from binpick.training.trainer import train_model

    part = _part_of(cell_cfg)
    models = PoseHierarchyModels(Path(root or cache_root()) / "pose-hierarchy" / pose_hierarchy_key(cell_cfg, cfg))
    if (models.root / "done.json").is_file():
        say(f"pose-hierarchy models for {Path(part).name} found in the cache ({models.root})")
        return models
    say(f"no pose-hierarchy models for {Path(part).name} yet: onboarding into {models.root}")
    clean = dataclasses.replace(cell_cfg, faults=type(cell_cfg.faults)())
    _detector(models, clean, part, cfg, say)
    say(f"capturing {cfg.pose_capture.n_samples} pose samples")
    capture_pose_dataset(models.pose_data, cfg.pose_capture, clean, part, say,
                         progress=every(100, lambda i, n: say(f"  pose samples {i}/{n}")))
    say(f"capturing occlusion pairs in {cfg.occlusion_capture.n_scenes} cluttered bins")
    capture_occlusion_dataset(models.occlusion_data, cfg.occlusion_capture, clean, part, say,
                              progress=every(10, lambda i, n: say(f"  occlusion scenes {i}/{n}")))
    metrics: dict[str, dict] = {"detector": json.loads(models.detector_metrics.read_text())}
    for kind in CNN_KINDS:
        train: TrainConfig = getattr(cfg, kind)
        say(f"training the {kind} CNN ({train.epochs} epochs)")
        metrics[kind] = train_model(kind, models.data_dir(kind), models.model_dir(kind), train, progress=True)
    write_json_atomic(models.root / "done.json", {
        "part": part, "onboarding": dataclasses.asdict(cfg), "metrics": metrics,
        "train_seconds": {"hog": metrics["detector"]["train_seconds"],
                          **{k: metrics[k]["train_seconds"] for k in CNN_KINDS}}})
    return models


def _detector(models: PoseHierarchyModels, cell_cfg: SimCellConfig, part: str, cfg: PoseHierarchyOnboardingConfig,
              say: Say) -> None:
    """Capture the detector samples, train and save the detector, score it on the held-out scenes."""
    from binpick.perception.hog_detector import (
        detect,
        evaluate_detections,
        save_detector,
    )
    from binpick.perception.hog_training import train_detector
    from binpick.synth.scan_captures import (
        capture_detector_samples,
        load_detector_samples,
    )

    if models.detector_metrics.is_file():
        return
    n = cfg.detector_capture.n_scenes
    say(f"capturing detector samples in {n} cluttered bins")
    capture_detector_samples(models.detector_data, cfg.detector_capture, cell_cfg, part, say,
                             progress=every(10, lambda i, k: say(f"  detector scenes {i}/{k}")))
    split = n - cfg.detector_test_scenes
    train = load_detector_samples(models.detector_data, slice(0, split))
    say(f"training the HOG detector on {len(train.positives)} positives, {len(train.negatives)} part-free images "
        f"and {len(train.frames)} scenes")
    t0 = time.perf_counter()
    trained = train_detector(train.positives, train.negatives, cfg.hog, train.scenes)
    seconds = time.perf_counter() - t0
    save_detector(trained.detector, models.detector)
    test = load_detector_samples(models.detector_data, slice(split, None))
    frames = test.frames
    m = evaluate_detections([detect(trained.detector, f) for f in frames], test.boxes)
    say(f"  detector on {len(frames)} held-out scenes: precision {m.precision:.3f}, recall {m.recall:.3f}")
    write_json_atomic(models.detector_metrics, {
        **dataclasses.asdict(m), "test_scenes": len(frames), "train_seconds": seconds, "positives": trained.positives,
        "negatives": trained.negatives, "hard_negatives_per_round": list(trained.hard_negatives_per_round)})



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
    from binpick.perception.occlusion_pairs import pair_patch
    from binpick.synth.pose_augment import OCCLUSION_LABELS

    size = (predictor.input_size or (32, 32))[0]

    def run(frame: Frame, box_a: np.ndarray, box_b: np.ndarray) -> str:
        scores = predictor(predictor.prepare([pair_patch(frame.rgb, box_a, box_b, size)]))
        return OCCLUSION_LABELS[int(np.argmax(np.asarray(scores).reshape(-1)))]

    return run


def build_controller(cell: Cell, models: PoseHierarchyModels | None, cfg: PoseHierarchyRecipeConfig,
                     on_select: Callable[[Selection], None] | None = None, detect: Detect | None = None,
                     estimate: Estimate | None = None, occlusion: Occlusion | None = None) -> PoseHierarchyController:
    """The controller on the onboarded models; any of ``detect``, ``estimate``, ``occlusion`` replaces its
    model (``models`` may be None when all three are given)."""
    from binpick.models.predictor import Predictor
    from binpick.perception.hog_detector import load_detector

    if models is None and None in (detect, estimate, occlusion):
        raise ConfigError("build_controller needs the onboarded models (onboard_pose_hierarchy) unless detect, "
                          "estimate and occlusion are all given")

    detect = detect or hog_detect(load_detector(models.detector))
    estimate = estimate or cnn_estimate(PoseEstimator.load(models.normal, models.position, threads=cfg.threads,
                                                           tta=cfg.tta))
    occlusion = occlusion or cnn_occlusion(Predictor.load(models.occlusion, threads=cfg.threads))
    return PoseHierarchyController(cell, detect, estimate, occlusion, cfg.controller, on_select=on_select)


# ----------------------------------------------------------------------------- run


def run_pose_hierarchy(cell: Cell, truth: GroundTruthSource, models: PoseHierarchyModels | None,
                       cfg: PoseHierarchyRecipeConfig, on_attempt: Callable[[AttemptRecord], None] | None = None,
                       on_select: Callable[[Selection], None] | None = None, detect: Detect | None = None,
                       estimate: Estimate | None = None, occlusion: Occlusion | None = None) -> PickRunReport:
    """Empty the bin with the recipe (Alg 1 until FindObject finds nothing, the bin is empty or the budgets
    run out); ``truth`` only scores. Parts reported upside down or unreachable are in ``skipped``.

    ``on_select`` sees each selection before the arm moves to it; ``detect`` / ``estimate`` /
    ``occlusion`` replace the models (tests).
    """
    controller = build_controller(cell, models, cfg, on_select, detect, estimate, occlusion)
    names = {p.id: p.name for p in truth.part_states()}
    records: list[AttemptRecord] = []
    skipped: dict[int, str] = {}
    clock = _clock(cell, truth)

    def on_cycle(r: PoseCycleResult) -> None:
        # the part the attempt ended at (aligning may switch to a part lying on the selected one)
        est = r.estimate or (r.selection.estimate if r.selection else None)
        pid = nearest_part(clock["centres"], est.p_base_m) if est is not None else None
        if r.attempted:
            records.append(_record(len(records) + 1, r, pid, names, clock, cell))
            if on_attempt:
                on_attempt(records[-1])
        if pid is not None and not r.success and r.reason.split(":")[0] in ("upside_down", "unreachable"):
            skipped[pid] = r.reason
        elif pid is not None and r.success:
            skipped.pop(pid, None)
        clock.update(_clock(cell, truth))

    cycles = controller.select_and_pick(cfg.max_attempts, cfg.max_idle_cycles, on_cycle, stop=lambda: bin_empty(truth))
    stop = next((c.reason for c in reversed(cycles) if not c.success), "attempt budget spent")
    report = finish_report(cell, truth, records, stop)
    left = {pid: why for pid, why in skipped.items() if pid in report.leftover}
    return dataclasses.replace(report, skipped=left, leftover={**report.leftover, **left})


def top_face_centres(truth: GroundTruthSource) -> dict[int, np.ndarray]:
    """``(3,)`` centre of each in-bin part's top face (the origin the pose labels use), base frame, metres."""
    out = {}
    for p in truth.part_states():
        if p.status == "in_bin":
            local = transform_points(invert_T(p.T_world_part), truth.part_surface_points(p.id))
            out[p.id] = transform_points(p.T_world_part, grasp_point_part(local)[None])[0]
    return out


def nearest_part(centres: dict[int, np.ndarray], point: np.ndarray) -> int | None:
    """The part whose top-face centre is nearest ``point`` in 3-D (stacked parts share their xy), or None."""
    return min(centres, key=lambda pid: float(np.linalg.norm(centres[pid] - point)), default=None)


def _clock(cell: Cell, truth: GroundTruthSource) -> dict:
    """Where every part is and how it is tilted when a cycle starts, and the clocks."""
    tilts = {p.id: float(np.degrees(np.arccos(np.clip(p.T_world_part[2, 2], -1.0, 1.0))))
             for p in truth.part_states() if p.status == "in_bin"}
    return {"wall": time.perf_counter(), "sim": cell.time_s(), "centres": top_face_centres(truth), "tilts": tilts}


def _record(n: int, r: PoseCycleResult, pid: int | None, names: dict[int, str], clock: dict, cell: Cell
            ) -> AttemptRecord:
    est = r.estimate
    tilt = clock["tilts"].get(pid) if pid is not None else None
    if tilt is None and est is not None:
        tilt = float(np.degrees(np.arccos(np.clip(est.normal_base[2], -1.0, 1.0))))
    return AttemptRecord(
        attempt=n, part_id=pid, part_name=names.get(pid, "?") if pid else "?", success=r.success, reason=r.reason,
        tilt_deg=tilt or 0.0, sim_s=cell.time_s() - clock["sim"], wall_s=time.perf_counter() - clock["wall"],
        aligning_iterations=sum(r.aligning_iterations))
