"""Models of recipe ``selfsup-grasp`` (seed 003): Mask R-CNN from labelled bin captures, the grasp-angle
network from the cell's own grasp attempts; cached by configuration.

Onboarding, every step resumable, each a cached step of :mod:`binpick.pipeline.cache`:

0. eq (1) of the overhead camera's colour and depth sensors, measured the paper's way over the empty
   bin (:func:`binpick.collect.color_depth_views.calibrate_color_depth`) when its depth has a sensor of
   its own;
1. bin captures of the parts (:func:`binpick.collect.bin_captures.capture_bins`: overhead RGB-D crops of
   the bin with instance ids) → Mask R-CNN (:func:`binpick.training.mask_rcnn_training.train_mask_rcnn`);
2. self-supervised grasp attempts (:func:`binpick.collect.grasp_attempts.capture_grasp_attempts`) → the
   grasp-angle network (``binpick train grasp``, the shared trainer);
3. the cell's empty-bin reference.

The key is a digest of the cell's description (cameras, tool, bin), the parts and every configuration below.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick.collect.bin_captures import BinCaptureConfig
from binpick.collect.grasp_config import GraspAttemptConfig
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError
from binpick.pipeline.cache import cached_step, part_identity
from binpick.recipes.empty_reference import onboard_empty_reference
from binpick.recipes.two_level_models import every
from binpick.training.config import TrainConfig, default_train_config
from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig

__all__ = ["SelfSupOnboardingConfig", "SelfSupModels", "selfsup_key", "onboard_selfsup"]

Say = Callable[[str], None]
SCOPE = "selfsup-grasp"


@dataclass(frozen=True)
class SelfSupOnboardingConfig:
    """What onboarding captures and trains (all of it goes into the cache key)."""

    bins: BinCaptureConfig = field(default_factory=lambda: BinCaptureConfig(n_images=120, n_parts=(3, 12)))
    segmenter: MaskRCNNTrainConfig = field(default_factory=lambda: MaskRCNNTrainConfig(epochs=20))
    attempts: GraspAttemptConfig = field(default_factory=GraspAttemptConfig)
    grasp: TrainConfig = field(default_factory=lambda: default_train_config("grasp"))


@dataclass(frozen=True)
class SelfSupModels:
    """The onboarded folders of one part set."""

    root: Path
    empty_reference: Path | None = None

    @property
    def bins(self) -> Path:
        return self.root / "bin-captures"

    @property
    def segmenter(self) -> Path:
        return self.root / "segmenter"

    @property
    def attempts(self) -> Path:
        return self.root / "grasp-attempts"

    @property
    def grasp(self) -> Path:
        return self.root / "grasp"

    @property
    def color_depth(self) -> Path:
        """The eq (1) calibration (absent when the depth is registered to the colour pixels)."""
        return self.root / "color-depth.json"

    def color_depth_map(self):
        """The calibrated :class:`~binpick.geometry.color_depth_map.ColorDepthMap`, None without one."""
        from binpick.calibration.color_depth_storage import load_color_depth_calibration

        return load_color_depth_calibration(self.color_depth).cmap if self.color_depth.is_file() else None

    @property
    def done(self) -> dict:
        """``done.json``: parts, onboarding config, both models' metrics and the attempts' counts."""
        return json.loads((self.root / "done.json").read_text())

    @property
    def class_of_part(self) -> dict[str, int]:
        """Object class (1, 2, …) of each part type, as the segmenter learnt them."""
        return dict(json.loads((self.bins / "manifest.json").read_text())["classes_by_part"])

    @property
    def class_names(self) -> tuple[str, ...]:
        by_id = {v: k for k, v in self.class_of_part.items()}
        return tuple(by_id[i] for i in sorted(by_id))


def selfsup_key(work: Workcell, parts: tuple[str, ...], cfg: SelfSupOnboardingConfig) -> dict:
    """What the captures and the models depend on; ConfigError when the cell's tool is not the jaw."""
    desc = work.cell.describe()
    if desc.tool.kind != "jaw":
        raise ConfigError(f"recipe selfsup-grasp grasps with the parallel-jaw tool, the cell has "
                          f"{desc.tool.kind!r}: give the cell the jaw gripper (tool.kind=jaw)",
                          setting=("tool.kind", "jaw"))
    return {"cell": desc.identity(), "parts": [part_identity(p) for p in parts],
            "onboarding": dataclasses.asdict(cfg)}


def _calibrate_color_depth(models: SelfSupModels, work: Workcell, say: Say) -> None:
    """Eq (1) over the empty bin, if the overhead camera has a depth sensor of its own."""
    from binpick.calibration.color_depth_storage import save_color_depth_calibration
    from binpick.collect.color_depth_views import calibrate_color_depth

    overhead = work.cell.describe().camera("overhead")
    if models.color_depth.is_file() or overhead.depth_intrinsics is None:
        return
    d, c = overhead.depth_intrinsics, overhead.intrinsics
    say(f"calibrating the overhead colour → depth map (eq 1) over the empty bin: {c.width}×{c.height} colour, "
        f"{d.width}×{d.height} depth")
    cal = calibrate_color_depth(work.cell, work.need_stager("the colour → depth calibration"))  # over an empty bin
    save_color_depth_calibration(models.color_depth, cal)
    say(f"  l = ({cal.cmap.l_x:.4f}, {cal.cmap.l_y:.4f}), b = ({cal.cmap.b_x:.2f}, {cal.cmap.b_y:.2f}) px")


def onboard_selfsup(work: Workcell, cfg: SelfSupOnboardingConfig, parts: tuple[str, ...],
                    say: Say = lambda _m: None, root: Path | None = None,
                    empty_reference: bool = True) -> SelfSupModels:
    """Both models of ``parts``: from the cache, or captured and trained now (resumable)."""
    names = ", ".join(Path(p).name for p in parts)

    def build(folder: Path) -> None:
        from binpick.collect.bin_captures import capture_bins
        from binpick.collect.grasp_attempts import capture_grasp_attempts
        from binpick.training.mask_rcnn_training import train_mask_rcnn
        from binpick.training.trainer import train_model

        models = SelfSupModels(folder)
        say(f"no selfsup-grasp models for {names} yet: onboarding into {folder}")
        _calibrate_color_depth(models, work, say)
        say(f"capturing {cfg.bins.n_images} labelled bins for the instance segmentation")
        capture_bins(models.bins, work, cfg.bins, say, progress=every(20, lambda i, n: say(f"  bins {i}/{n}")))
        say(f"training Mask R-CNN ({cfg.segmenter.epochs} epochs at {cfg.segmenter.input_size[0]}×"
            f"{cfg.segmenter.input_size[1]})")
        seg = train_mask_rcnn(models.bins, models.segmenter, cfg.segmenter, progress=True)
        say(f"collecting {cfg.attempts.n_attempts} self-supervised grasp attempts")
        capture_grasp_attempts(models.attempts, work, cfg.attempts, say,
                               progress=every(250, lambda i, n: say(f"  attempts {i}/{n}")))
        say(f"training the grasp-angle network ({cfg.grasp.epochs} epochs)")
        grasp = train_model("grasp", models.attempts, models.grasp, cfg.grasp, progress=True)
        attempts = json.loads((models.attempts / "manifest.json").read_text())
        from binpick.atomic_io import write_json_atomic

        write_json_atomic(folder / "done.json", {
            "parts": list(parts), "onboarding": dataclasses.asdict(cfg),
            "metrics": {"segmenter": seg, "grasp": grasp},
            "attempts": {k: attempts[k] for k in ("attempts", "n_samples", "successes", "skipped")},
            "train_seconds": {"segmenter": seg.get("train_seconds"), "grasp": grasp.get("train_seconds")}})

    empty = onboard_empty_reference(work, say, root) if empty_reference else None  # first: on the fresh cell
    folder = cached_step(SCOPE, "models", selfsup_key(work, parts, cfg), build, say, root,
                         verify=("segmenter/*", "grasp/*", "*.json"), what=f"selfsup-grasp models of {names}")
    return SelfSupModels(folder, empty)
