"""Onboard a part for seed 000 the way a user would: photos → calibration → synthesis → training, cached.

Steps (each a cached step of :mod:`binpick.pipeline.cache`, keyed by the cell's
description, the parts and the configuration below; an interrupted step resumes):

1. ``session``: the photo session (the cell's photographer shoots it, or the user's own folder,
   ``OnboardingConfig.photos``) and the overhead and wrist_left calibrations from its board views;
2. ``locator-<variant>``: the level-1 dataset synthesised from the photos and the CFN trained on it;
3. ``segmenter-<variant>``: the level-2 dataset and the wrist U-Net;
4. the cell's empty-bin reference (:mod:`binpick.recipes.empty_reference`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2

from binpick.collect.workcell import PhotoRequest, Workcell
from binpick.errors import ConfigError
from binpick.pipeline.cache import cached_step, part_identity
from binpick.recipes.empty_reference import onboard_empty_reference
from binpick.synth.config import AugmentConfig
from binpick.synth.from_photos import synthesize_from_photos
from binpick.training.config import TrainConfig, default_train_config

__all__ = ["OnboardingConfig", "ModelSet", "onboard", "every", "PHOTO_FORMAT"]

Say = Callable[[str], None]
SCOPE = "two-level"
# Bumped when the photo session writes something new a recipe reads (2: manifest.json's part_height_m), so a
# cached session from before is shot again instead of failing.
PHOTO_FORMAT = 2


@dataclass(frozen=True)
class OnboardingConfig:
    """How the models of a part set are made (all of it goes into the cache keys).

    ``photos``: a photo folder of the user's own (the layout ``binpick photos`` writes); None: the cell's
    photographer shoots it.
    """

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
    photos: str | None = None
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
    empty_reference: Path | None = None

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


def _session_key(work: Workcell, cfg: OnboardingConfig, parts: tuple[str, ...]) -> dict:
    return {"cell": work.cell.describe().identity(), "photo_format": PHOTO_FORMAT,
            "parts": [part_identity(p) for p in parts],
            "photos": part_identity(cfg.photos) if cfg.photos else [cfg.lights, cfg.backgrounds, cfg.board_views,
                                                                     cfg.part_poses, cfg.wrist_positions, cfg.seed]}


def _model_key(kind: str, cfg: OnboardingConfig, variant: str) -> dict:
    samples = cfg.level1_samples if kind == "locator" else cfg.level2_samples
    synth = {"augment": dataclasses.asdict(cfg.augment), "all_part_lights": cfg.all_part_lights,
             "extra_parts": cfg.level2_extra_parts if kind == "segmenter" else None}
    return {"kind": kind, "variant": variant, "samples": samples, "seed": cfg.seed, "synth": synth,
            "train": dataclasses.asdict(getattr(cfg, kind))}


def onboard(work: Workcell, cfg: OnboardingConfig, parts: tuple[str, ...], say: Say = lambda _m: None,
            root: Path | None = None, workers: int | None = None, locator_variant: str | None = None,
            empty_reference: bool = True) -> ModelSet:
    """The models of ``parts``: from the cache, or made now (photos → … → training).

    ``locator_variant`` trains the locator on another dataset variant than ``cfg.variant`` (seed 000
    Table 1 compares A–D); the segmenter always uses ``cfg.variant``.
    """
    names = ", ".join(Path(p).name for p in parts)
    empty = onboard_empty_reference(work, say, root) if empty_reference else None  # first: on the fresh cell
    session = cached_step(SCOPE, "session", _session_key(work, cfg, parts),
                          lambda d: _session(d, work, cfg, parts, say), say, root, verify=("*.yaml",),
                          what=f"photo session of {names}")
    photos = Path(cfg.photos) if cfg.photos else session / "photos"
    loc_variant = locator_variant or cfg.variant
    out: dict[str, Path] = {}
    for level, kind, variant, n in ((1, "locator", loc_variant, cfg.level1_samples),
                                    (2, "segmenter", cfg.variant, cfg.level2_samples)):
        key = {"session": session.name, **_model_key(kind, cfg, variant)}
        out[kind] = cached_step(
            SCOPE, f"{kind}-{variant}", key,
            lambda d, level=level, kind=kind, variant=variant, n=n: _train(d, photos, session, level, kind, variant,
                                                                           n, cfg, workers, say),
            say, root, verify=("model/*",), what=f"{kind} ({variant}) of {names}") / "model"
    return ModelSet(session, photos, out["locator"], out["segmenter"], session / "overhead.yaml",
                    session / "wrist_left.yaml", empty)


def _session(folder: Path, work: Workcell, cfg: OnboardingConfig, parts: tuple[str, ...], say: Say) -> None:
    photos = Path(cfg.photos) if cfg.photos else folder / "photos"
    if not (photos / "manifest.json").is_file():
        if cfg.photos:
            raise ConfigError(f"photo folder {photos} has no manifest.json: shoot it with the layout binpick's "
                              "photo session writes")
        if work.photographer is None:
            raise ConfigError("this cell has no photographer: give a photo folder of your own (onboarding.photos)")
        say(f"no models for {', '.join(Path(p).name for p in parts)} yet: shooting the photos into {photos}")
        request = PhotoRequest(parts=tuple(parts), lights=cfg.lights, backgrounds=cfg.backgrounds,
                               board_views=cfg.board_views, part_poses=cfg.part_poses,
                               wrist_positions=cfg.wrist_positions, seed=cfg.seed)
        work.photographer(photos, request, lambda m: say(f"photos: {m}"))
    _calibrate(folder, photos, say)


def _train(folder: Path, photos: Path, session: Path, level: int, kind: str, variant: str, n_samples: int,
           cfg: OnboardingConfig, workers: int | None, say: Say) -> None:
    from binpick.calibration import load_intrinsics
    from binpick.training.trainer import train_model

    camera = load_intrinsics(session / ("overhead.yaml" if level == 1 else "wrist_left.yaml"))
    say(f"synthesising the level-{level} dataset (variant {variant})")
    extra = {"extra_parts": cfg.level2_extra_parts} if level == 2 else {}
    synthesize_from_photos(photos, folder / "dataset", level, camera, variant, cfg.seed, n_samples, workers, say,
                           all_part_lights=cfg.all_part_lights and level == 2, augment=cfg.augment, **extra)
    say(f"training the {kind}")
    train_model(kind, folder / "dataset", folder / "model", getattr(cfg, kind), progress=True)


def _calibrate(folder: Path, photos: Path, say: Say) -> None:
    """Overhead and wrist_left intrinsics from the session's board views (k3 fixed: narrow lenses)."""
    from binpick.calibration import calibrate_camera, save_calibration

    board = json.loads((photos / "manifest.json").read_text())["board"]
    for path, pattern in ((folder / "overhead.yaml", "overhead/view_*.png"),
                          (folder / "wrist_left.yaml", "wrist/view_*_wrist_left.png")):
        if not path.is_file():
            say(f"calibrating {path.stem} from the board views")
            files = sorted((photos / "calibration").glob(pattern))
            cal = calibrate_camera(files, (board["cols"], board["rows"]), board["square_m"], flags=cv2.CALIB_FIX_K3)
            save_calibration(path, cal)
