"""``binpick synth`` as a function: a photo folder → a level-1 or level-2 dataset."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

from binpick.geometry.camera import CameraIntrinsics

__all__ = ["synthesize_from_photos"]


def synthesize_from_photos(photos: Path, out: Path, level: int, camera: CameraIntrinsics | None, variant: str,
                           seed: int, n_samples: int | None = None, workers: int | None = None,
                           say: Callable[[str], None] = lambda _m: None, all_part_lights: bool = False,
                           **overrides):
    """``binpick synth`` as a function: the photo folder → a level-1 or level-2 dataset (resumable).

    Returns the :class:`~binpick.synth.dataset.SynthesisReport` and the loaded inputs.

    ``n_samples`` sets the keep fraction p so that about that many combinations are kept,
    drawn over every background and part (None: the variant's own p). ``overrides`` are
    :class:`~binpick.synth.config.SynthConfig` fields (e.g. ``augment``, ``extra_parts``);
    ``all_part_lights`` cuts each part out of its photos under every light, not one.
    """
    from binpick.synth import synthesize
    from binpick.synth.photo_folder import load_photo_folder

    inputs = load_photo_folder(photos, level, camera, variant=variant, all_part_lights=all_part_lights)
    for w in inputs.warnings:
        say(f"warning: {w}")
    config = inputs.config(level, seed=seed, **overrides)
    if n_samples is not None:
        n_total = len(inputs.backgrounds) * len(inputs.parts) * config.n_theta * config.n_x * config.n_y
        config = dataclasses.replace(config, keep_fraction=min(1.0, n_samples / n_total))
    report = synthesize(out, inputs.backgrounds, inputs.parts, view_size_m=inputs.view_size_m, camera=camera,
                      no_distortion=camera is None, config=config, interferents=inputs.interferents,
                      class_names=inputs.class_names, workers=workers or os.cpu_count() or 1, progress=True,
                      mp_context="spawn",  # fork after OpenCV (ROI extraction) ran can deadlock its pool
                      variant_info=inputs.variant_info(), warnings=inputs.warnings)
    return report, inputs
