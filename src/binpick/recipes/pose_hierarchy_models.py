"""Onboarding of recipe ``pose-hierarchy`` (seed 001): the HOG detector and the three CNNs, cached.

Cached under the step ``pose-hierarchy/models-<key>`` (:mod:`binpick.pipeline.cache`; the key a digest
of the part's identity, the cell's description and every configuration below):

1. detector samples in cluttered bins → the HOG + linear SVM detector (hard negatives mined),
   precision and recall on the held-out last scenes;
2. the pose dataset (1,726 shots of one part, flat or inclined up to 29°, the camera tilted up to
   45°) → the normal CNN and the position CNN;
3. the occlusion dataset (close pairs in cluttered bins, labelled from the scene's occlusion relations)
   → the occlusion CNN;

each CNN through the shared trainer (``binpick train normal|position|occlusion``). Every step resumes;
``done.json`` is written last; the cell's empty-bin reference is onboarded beside it.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick.atomic_io import write_json_atomic
from binpick.collect.detector_captures import DetectorCaptureConfig
from binpick.collect.occlusion_captures import OcclusionCaptureConfig
from binpick.collect.pose_config import PoseCaptureConfig
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, UnknownNameError
from binpick.perception.hog_detector import HogConfig
from binpick.pipeline.cache import cached_step, part_identity
from binpick.recipes.empty_reference import onboard_empty_reference
from binpick.recipes.two_level_models import every
from binpick.training.config import TrainConfig, default_train_config

__all__ = ["CNN_KINDS", "PoseHierarchyOnboardingConfig", "PoseHierarchyModels", "pose_hierarchy_key",
           "onboard_pose_hierarchy"]

Say = Callable[[str], None]
CNN_KINDS = ("normal", "position", "occlusion")
SCOPE = "pose-hierarchy"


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
class PoseHierarchyModels:
    """The onboarded files of one part: the detector, the three model folders and their datasets."""

    root: Path
    empty_reference: Path | None = None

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
            raise UnknownNameError("pose-hierarchy model", kind, CNN_KINDS)
        return self.root / kind

    def data_dir(self, kind: str) -> Path:
        """The dataset CNN ``kind`` trains on."""
        return self.occlusion_data if kind == "occlusion" else self.pose_data

    @property
    def done(self) -> dict:
        """``done.json``: the part, the onboarding config, every model's metrics and training seconds."""
        return json.loads((self.root / "done.json").read_text())


def _part_of(parts: tuple[str, ...]) -> str:
    if len(parts) != 1:
        raise ConfigError(f"recipe pose-hierarchy learns one part (the thesis: a rotationally symmetric bracket), got "
                          f"{len(parts)}: give one part (default octagonal_prism)")
    return parts[0]


def pose_hierarchy_key(work: Workcell, parts: tuple[str, ...], cfg: PoseHierarchyOnboardingConfig) -> dict:
    """What the captures and the models depend on."""
    return {"part": part_identity(_part_of(parts)), "cell": work.cell.describe().identity(),
            "onboarding": dataclasses.asdict(cfg)}


def onboard_pose_hierarchy(work: Workcell, cfg: PoseHierarchyOnboardingConfig, parts: tuple[str, ...],
                           say: Say = lambda _m: None, root: Path | None = None,
                           empty_reference: bool = True) -> PoseHierarchyModels:
    """The detector and CNNs of the one part: from the cache, or captured and trained now (resumable)."""
    part = _part_of(parts)

    def build(folder: Path) -> None:
        from binpick.collect.occlusion_captures import capture_occlusion_dataset
        from binpick.collect.pose_captures import capture_pose_dataset
        from binpick.training.trainer import train_model

        models = PoseHierarchyModels(folder)
        say(f"no pose-hierarchy models for {Path(part).name} yet: onboarding into {folder}")
        _detector(models, work, cfg, say)
        say(f"capturing {cfg.pose_capture.n_samples} pose samples")
        capture_pose_dataset(models.pose_data, work, cfg.pose_capture, say,
                             progress=every(100, lambda i, n: say(f"  pose samples {i}/{n}")))
        say(f"capturing occlusion pairs in {cfg.occlusion_capture.n_scenes} cluttered bins")
        capture_occlusion_dataset(models.occlusion_data, work, cfg.occlusion_capture, say,
                                  progress=every(10, lambda i, n: say(f"  occlusion scenes {i}/{n}")))
        metrics: dict[str, dict] = {"detector": json.loads(models.detector_metrics.read_text())}
        for kind in CNN_KINDS:
            train: TrainConfig = getattr(cfg, kind)
            say(f"training the {kind} CNN ({train.epochs} epochs)")
            metrics[kind] = train_model(kind, models.data_dir(kind), models.model_dir(kind), train, progress=True)
        write_json_atomic(folder / "done.json", {
            "part": part, "onboarding": dataclasses.asdict(cfg), "metrics": metrics,
            "train_seconds": {"hog": metrics["detector"]["train_seconds"],
                              **{k: metrics[k]["train_seconds"] for k in CNN_KINDS}}})

    empty = onboard_empty_reference(work, say, root) if empty_reference else None  # first: on the fresh cell
    folder = cached_step(SCOPE, "models", pose_hierarchy_key(work, parts, cfg), build, say, root,
                         verify=("detector.json", "normal/*", "position/*", "occlusion/*", "done.json"),
                         what=f"pose-hierarchy models of {Path(part).name}")
    return PoseHierarchyModels(folder, empty)


def _detector(models: PoseHierarchyModels, work: Workcell, cfg: PoseHierarchyOnboardingConfig, say: Say) -> None:
    """Capture the detector samples, train and save the detector, score it on the held-out scenes."""
    from binpick.collect.detector_captures import (
        capture_detector_samples,
        load_detector_samples,
    )
    from binpick.perception.boxes import evaluate_detections
    from binpick.perception.hog_detector import detect, save_detector
    from binpick.perception.hog_training import train_detector

    if models.detector_metrics.is_file():
        return
    n = cfg.detector_capture.n_scenes
    say(f"capturing detector samples in {n} cluttered bins")
    capture_detector_samples(models.detector_data, work, cfg.detector_capture, say,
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
