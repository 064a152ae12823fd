"""Onboard a part the way a user would: photos → calibration → synthesis → training, cached.

The cache key covers everything the models depend on (part names or mesh bytes,
the cell's cameras and bin, and every config below), so a second run with the
same inputs starts at once and a changed input retrains. Each finished step
leaves its files in the cache folder; an interrupted onboarding resumes at the
step it was in (synthesis and training resume themselves).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2

from binpick import __version__
from binpick.atomic_io import write_json_atomic
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.camera import CameraIntrinsics
from binpick.synth.config import AugmentConfig
from binpick.synth.from_photos import synthesize_from_photos
from binpick.training.config import TrainConfig, default_train_config

__all__ = ["OnboardingConfig", "ModelSet", "onboard", "cache_root", "onboarding_key", "photos_key", "model_key",
           "every"]

Say = Callable[[str], None]


@dataclass(frozen=True)
class OnboardingConfig:
    """How the models of a part set are made (all of it goes into the cache key)."""

    lights: tuple[str, ...] = ("strong", "weak")
    backgrounds: int = 8  # seed 000 dataset D: eight backgrounds
    board_views: int = 14
    part_poses: int = 3  # photos of each part: flat, then dropped on other faces
    variant: str = "D"
    level1_samples: int = 2400  # the paper's series 1 size, spread over every background (keep fraction p)
    level2_samples: int = 600  # the paper's series 2 size
    # Photometric and flip augmentation of both datasets: the cell's random light is often darker
    # or warmer than any background photo.
    augment: AugmentConfig = field(default_factory=lambda: AugmentConfig(
        p_brightness=0.5, brightness=(-0.25, 0.1), p_contrast=0.5, contrast=(0.6, 1.3), p_gamma=0.5,
        gamma=(0.8, 1.8), p_channel_shuffle=0.1, p_noise=0.3, p_blur=0.3, p_hflip=0.5, p_vflip=0.5))
    # Cut each part out under every photographed light too (its mask from the strong-light photo),
    # for the wrist dataset only. Off: measured on cuboids it lowered the CFN's accuracy in strong
    # light and the segmenter's F1 (0.92 → 0.76), and did not make weak-light parts segmentable.
    all_part_lights: bool = False
    level2_extra_parts: tuple[int, int] = (0, 3)  # more parts around the pasted one: clutter, all labelled
    wrist_positions: int = 5  # wrist backgrounds per light (bin centre, then towards its corners)
    locator: TrainConfig = field(default_factory=lambda: default_train_config("locator"))
    segmenter: TrainConfig = field(default_factory=lambda: default_train_config("segmenter"))
    seed: int = 0


@dataclass(frozen=True)
class ModelSet:
    """The files a two-level picker runs on (each model folder has its dataset beside it)."""

    root: Path  # the photo session's cache folder
    photos: Path
    locator: Path
    segmenter: Path
    overhead_calibration: Path
    wrist_calibration: Path

    @property
    def overhead_background(self) -> Path:
        return self.photos / "backgrounds" / "overhead" / "strong.png"

    @property
    def locator_data(self) -> Path:
        return self.locator.parent / "dataset"

    @property
    def segmenter_data(self) -> Path:
        return self.segmenter.parent / "dataset"


def every(k: int, fn: Callable[[int, int], None]) -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback that passes every ``k``-th call (and the last) to ``fn``."""
    return lambda i, n: fn(i, n) if i % k == 0 or i == n else None


def cache_root() -> Path:
    """``$BINPICK_CACHE``, else ``~/.cache/binpick``."""
    return Path(os.environ.get("BINPICK_CACHE") or Path.home() / ".cache" / "binpick")


def _digest(record: dict) -> str:
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


# Bumped when the photo session writes something new a recipe reads (2: manifest.json's part_height_m), so a
# cached session from before is shot again instead of failing.
PHOTO_FORMAT = 2


def photos_key(cell_cfg: SimCellConfig, cfg: OnboardingConfig) -> str:
    """Hex digest of what the photos and calibrations depend on."""
    cell = cell_cfg.to_dict()
    return _digest({"version": __version__, "photo_format": PHOTO_FORMAT,
                    "parts": [part_identity(p) for p in cell_cfg.parts],
                    "cameras": cell["cameras"], "bin": cell["bin"], "tool": cell_cfg.tool.identity(),
                    "photos": [cfg.lights, cfg.backgrounds, cfg.board_views, cfg.part_poses, cfg.wrist_positions,
                               cfg.seed]})


def model_key(kind: str, cfg: OnboardingConfig, variant: str) -> str:
    """Hex digest of what one model depends on beyond the photos."""
    samples = cfg.level1_samples if kind == "locator" else cfg.level2_samples
    synth = {"augment": dataclasses.asdict(cfg.augment), "all_part_lights": cfg.all_part_lights,
             "extra_parts": cfg.level2_extra_parts if kind == "segmenter" else None}
    return _digest({"kind": kind, "variant": variant, "samples": samples, "seed": cfg.seed, "synth": synth,
                    "train": dataclasses.asdict(getattr(cfg, kind))})


def onboarding_key(cell_cfg: SimCellConfig, cfg: OnboardingConfig) -> str:
    """Hex digest of everything the two models depend on."""
    return _digest({"photos": photos_key(cell_cfg, cfg), "locator": model_key("locator", cfg, cfg.variant),
                    "segmenter": model_key("segmenter", cfg, cfg.variant)})


def onboard(cell_cfg: SimCellConfig, cfg: OnboardingConfig, say: Say = lambda _m: None,
            root: Path | None = None, workers: int | None = None,
            locator_variant: str | None = None) -> ModelSet:
    """The models of ``cell_cfg.parts``: from the cache, or made now (photos → … → training).

    ``locator_variant`` trains the locator on another dataset variant than ``cfg.variant``
    (seed 000 Table 1 compares A–D); the segmenter always uses ``cfg.variant``.
    """
    names = ", ".join(Path(p).name for p in cell_cfg.parts)
    base = Path(root or cache_root()) / "two-level" / photos_key(cell_cfg, cfg)
    loc_variant = locator_variant or cfg.variant
    ms = ModelSet(base, base / "photos", base / f"locator-{loc_variant}-{model_key('locator', cfg, loc_variant)}" / "model",
                  base / f"segmenter-{cfg.variant}-{model_key('segmenter', cfg, cfg.variant)}" / "model",
                  base / "overhead.yaml", base / "wrist_left.yaml")
    if all((d.parent / "done.json").is_file() for d in (ms.locator, ms.segmenter)):
        say(f"models for {names} found in the cache ({base})")
        return ms
    say(f"no models for {names} yet: onboarding into {base}")
    _photos(ms, cell_cfg, cfg, say)
    cams = _calibrate(ms, say)
    for level, camera, kind, n_samples, variant in ((1, cams[0], "locator", cfg.level1_samples, loc_variant),
                                                     (2, cams[1], "segmenter", cfg.level2_samples, cfg.variant)):
        model_dir: Path = getattr(ms, kind)
        if (model_dir.parent / "done.json").is_file():
            continue
        say(f"synthesising the level-{level} dataset (variant {variant})")
        extra = {"extra_parts": cfg.level2_extra_parts} if level == 2 else {}
        synthesize_from_photos(ms.photos, model_dir.parent / "dataset", level, camera, variant, cfg.seed,
                               n_samples, workers, say, all_part_lights=cfg.all_part_lights and level == 2,
                               augment=cfg.augment,
                               **extra)
        say(f"training the {kind}")
        from binpick.training.trainer import train_model

        metrics = train_model(kind, model_dir.parent / "dataset", model_dir, getattr(cfg, kind), progress=True)
        write_json_atomic(model_dir.parent / "done.json", {"kind": kind, "variant": variant, "parts": list(cell_cfg.parts),
                                                           "onboarding": dataclasses.asdict(cfg),
                                                           "metrics": metrics})
    return ms


def _photos(ms: ModelSet, cell_cfg: SimCellConfig, cfg: OnboardingConfig, say: Say) -> None:
    if (ms.photos / "manifest.json").is_file():
        return
    from binpick.cell.sim.photo_session import PhotoSessionConfig, shoot_photos

    session = PhotoSessionConfig(lights=cfg.lights, parts=cell_cfg.parts, board_views=cfg.board_views,
                                 seed=cfg.seed, backgrounds=cfg.backgrounds, part_poses=cfg.part_poses,
                                 wrist_positions=cfg.wrist_positions)
    shoot_photos(ms.photos, session, dataclasses.replace(cell_cfg, contamination=False),
                 progress=lambda m: say(f"photos: {m}"))


def _calibrate(ms: ModelSet, say: Say) -> tuple[CameraIntrinsics, CameraIntrinsics]:
    """Overhead and wrist_left intrinsics from the session's board views (k3 fixed: narrow lenses)."""
    from binpick.calibration import calibrate_camera, load_intrinsics, save_calibration

    board = json.loads((ms.photos / "manifest.json").read_text())["board"]
    out = []
    for path, pattern in ((ms.overhead_calibration, "overhead/view_*.png"),
                          (ms.wrist_calibration, "wrist/view_*_wrist_left.png")):
        if not path.is_file():
            say(f"calibrating {path.stem} from the board views")
            files = sorted((ms.photos / "calibration").glob(pattern))
            cal = calibrate_camera(files, (board["cols"], board["rows"]), board["square_m"], flags=cv2.CALIB_FIX_K3)
            save_calibration(path, cal)
        out.append(load_intrinsics(path))
    return out[0], out[1]


def part_identity(spec: str) -> str:
    """A built-in part's name, or a mesh file's content hash (a renamed file is the same part)."""
    p = Path(spec)
    if p.suffix.lower() in (".stl", ".obj") and p.is_file():
        return "sha256:" + hashlib.sha256(p.read_bytes()).hexdigest()
    return spec
