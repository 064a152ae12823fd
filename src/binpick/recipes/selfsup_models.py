"""Models of recipe ``selfsup-grasp`` (seed 003): Mask R-CNN from labelled bin captures, the grasp-angle
network from the cell's own grasp attempts; cached by configuration.

Onboarding, every step resumable, ``done.json`` last:

0. eq (1) of the overhead camera's colour and depth sensors, measured the paper's way over the empty
   bin (:func:`binpick.calibration.color_depth.calibrate_color_depth`) when its depth has a sensor of
   its own;
1. bin captures of the jaw cell's parts (:func:`binpick.synth.bin_captures.capture_bins`: overhead
   RGB-D crops of the bin with instance ids) → Mask R-CNN
   (:func:`binpick.training.mask_rcnn_training.train_mask_rcnn`);
2. self-supervised grasp attempts (:func:`binpick.synth.grasp_attempts.capture_grasp_attempts`) → the
   grasp-angle network (``binpick train grasp``, the shared trainer).

The cache key is a digest of the parts, the cameras, the bin, the tool and every configuration below.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from binpick import __version__
from binpick.atomic_io import write_json_atomic
from binpick.cell.sim.config import SimCellConfig
from binpick.errors import ConfigError
from binpick.recipes.onboarding import cache_root, every, part_identity
from binpick.synth.bin_captures import BinCaptureConfig
from binpick.synth.grasp_attempts import GraspAttemptConfig
from binpick.training.config import TrainConfig, default_train_config
from binpick.training.mask_rcnn_training import MaskRCNNTrainConfig

__all__ = ["SelfSupOnboardingConfig", "SelfSupModels", "selfsup_key", "onboard_selfsup"]

Say = Callable[[str], None]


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
        from binpick.calibration.color_depth import load_color_depth_calibration

        return load_color_depth_calibration(self.color_depth).cmap if self.color_depth.is_file() else None

    @property
    def done(self) -> dict:
        """``done.json``: parts, onboarding config, both models' metrics and the attempts' counts."""
        return json.loads((self.root / "done.json").read_text())

    @property
    def class_of_part(self) -> dict[str, int]:
        """Object class (1, 2, …) of each part type, as the segmenter learnt them."""
        return dict(json.loads((self.bins / "manifest.json").read_text())["classes_by_part"])


def selfsup_key(cell_cfg: SimCellConfig, cfg: SelfSupOnboardingConfig) -> str:
    """Hex digest of what the captures and the models depend on."""
    if cell_cfg.tool.kind != "jaw":
        raise ConfigError(f"recipe selfsup-grasp grasps with the parallel-jaw tool, the cell has "
                          f"{cell_cfg.tool.kind!r}: --set tool.kind=jaw (binpick run sets it for this recipe)")
    cell = cell_cfg.to_dict()
    record = {"version": __version__, "parts": [part_identity(p) for p in cell_cfg.parts],
              "cameras": cell["cameras"], "bin": cell["bin"], "tool": cell_cfg.tool.identity(),
              "onboarding": dataclasses.asdict(cfg)}
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _calibrate_color_depth(models: SelfSupModels, cell_cfg: SimCellConfig, say: Say) -> None:
    """Eq (1) over the empty bin, if the overhead camera has a depth sensor of its own."""
    from binpick.calibration.color_depth import calibrate_color_depth, save_color_depth_calibration
    from binpick.cell.sim.cell import SimCell

    overhead = next(c for c in cell_cfg.cameras if c.name == "overhead")
    if models.color_depth.is_file() or overhead.depth_size_px is None:
        return
    say(f"calibrating the overhead colour → depth map (eq 1) over the empty bin: "
        f"{overhead.width}×{overhead.height} colour, {overhead.depth_size_px[0]}×{overhead.depth_size_px[1]} depth")
    cal = calibrate_color_depth(SimCell(dataclasses.replace(cell_cfg, n_parts=0)))
    save_color_depth_calibration(models.color_depth, cal)
    say(f"  l = ({cal.cmap.l_x:.4f}, {cal.cmap.l_y:.4f}), b = ({cal.cmap.b_x:.2f}, {cal.cmap.b_y:.2f}) px")


def onboard_selfsup(cell_cfg: SimCellConfig, cfg: SelfSupOnboardingConfig, say: Say = lambda _m: None,
                    root: Path | None = None) -> SelfSupModels:
    """Both models of ``cell_cfg.parts``: from the cache, or captured and trained now (resumable)."""
    from binpick.synth.bin_captures import capture_bins
    from binpick.synth.grasp_attempts import capture_grasp_attempts
    from binpick.training.mask_rcnn_training import train_mask_rcnn
    from binpick.training.trainer import train_model

    models = SelfSupModels(Path(root or cache_root()) / "selfsup-grasp" / selfsup_key(cell_cfg, cfg))
    names = ", ".join(Path(p).name for p in cell_cfg.parts)
    if (models.root / "done.json").is_file():
        say(f"selfsup-grasp models for {names} found in the cache ({models.root})")
        return models
    say(f"no selfsup-grasp models for {names} yet: onboarding into {models.root}")
    clean = dataclasses.replace(cell_cfg, faults=type(cell_cfg.faults)())
    _calibrate_color_depth(models, clean, say)
    say(f"capturing {cfg.bins.n_images} labelled bins for the instance segmentation")
    capture_bins(models.bins, clean, cfg.bins, say, progress=every(20, lambda i, n: say(f"  bins {i}/{n}")))
    say(f"training Mask R-CNN ({cfg.segmenter.epochs} epochs at {cfg.segmenter.input_size[0]}×"
        f"{cfg.segmenter.input_size[1]})")
    seg = train_mask_rcnn(models.bins, models.segmenter, cfg.segmenter, progress=True)
    say(f"collecting {cfg.attempts.n_attempts} self-supervised grasp attempts")
    capture_grasp_attempts(models.attempts, cfg.attempts, clean, say,
                           progress=every(250, lambda i, n: say(f"  attempts {i}/{n}")))
    say(f"training the grasp-angle network ({cfg.grasp.epochs} epochs)")
    grasp = train_model("grasp", models.attempts, models.grasp, cfg.grasp, progress=True)
    attempts = json.loads((models.attempts / "manifest.json").read_text())
    write_json_atomic(models.root / "done.json", {
        "parts": list(cell_cfg.parts), "onboarding": dataclasses.asdict(cfg),
        "metrics": {"segmenter": seg, "grasp": grasp},
        "attempts": {k: attempts[k] for k in ("attempts", "n_samples", "successes", "skipped")},
        "train_seconds": {"segmenter": seg.get("train_seconds"), "grasp": grasp.get("train_seconds")}})
    return models
