"""``binpick synth`` as a function: a photo folder → a level-1 or level-2 dataset."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

from binpick.geometry.camera import CameraIntrinsics

__all__ = ["PAPER_SAMPLES", "BYTES_PER_PIXEL", "estimated_bytes", "check_disk", "synthesize_from_photos"]

PAPER_SAMPLES = {1: 2400, 2: 600}
"""Seed 000's own dataset sizes (§4.1): what ``binpick synth`` writes unless asked for another count."""

BYTES_PER_PIXEL = 1.1
"""Bytes on disk per output pixel of a sample (the image's PNG, its class and instance masks, its label
line), measured: 57,600 series-1 samples of 256 × 256 took 3.5 GB (0.93 B/px); rounded up."""


def estimated_bytes(n_samples: int, sizes_px: list[tuple[int, int]], image_size: tuple[int, int] | None) -> int:
    """About how many bytes ``n_samples`` samples take: each ``image_size`` (width, height), or, when None, the
    mean of the backgrounds' ``sizes_px``."""
    if image_size is not None:
        px = image_size[0] * image_size[1]
    else:
        px = sum(w * h for w, h in sizes_px) / max(len(sizes_px), 1)
    return int(n_samples * px * BYTES_PER_PIXEL)


def check_disk(out: Path, need_bytes: int, n_samples: int | None = None) -> int:
    """The free bytes where ``out`` is written; raises ConfigError, before anything is written, when
    ``need_bytes`` (of ``n_samples`` samples, if known) would not fit in them (with 5 % to spare); its hint
    is the ``samples`` count that would."""
    import shutil

    from binpick.errors import ConfigError

    where = Path(out).resolve()
    while not where.exists() and where != where.parent:
        where = where.parent
    free = shutil.disk_usage(where).free
    if need_bytes * 1.05 > free:
        fit = int(free / 1.05 / (need_bytes / n_samples)) if n_samples else 0
        raise ConfigError(f"synthesis needs about {need_bytes / 1e9:.2f} GB but {where} has {free / 1e9:.2f} GB "
                          f"free: ask for fewer samples (about {fit:,} fit) or write the dataset to another disk",
                          setting=("samples", str(max(fit, 1))), scope="synthesis")
    return free


def synthesize_from_photos(photos: Path, out: Path, level: int, camera: CameraIntrinsics | None, variant: str,
                           seed: int, n_samples: int | None = None, workers: int | None = None,
                           say: Callable[[str], None] = lambda _m: None, all_part_lights: bool = False,
                           check_free_disk: bool = True, **overrides):
    """``binpick synth`` as a function: the photo folder → a level-1 or level-2 dataset (resumable).

    Returns the :class:`~binpick.synth.dataset.SynthesisReport` and the loaded inputs.

    ``n_samples`` sets the keep fraction p so that about that many combinations are kept,
    drawn over every background and part (None: the variant's own p). Before anything is written, the
    size on disk is estimated and said, and a run that would not fit on the free disk is refused
    (``check_free_disk``). ``overrides`` are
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
    if check_free_disk:
        import cv2
        import numpy as np

        from binpick.synth.grid import candidate_shape

        n_total = int(np.prod(candidate_shape(len(inputs.backgrounds), len(inputs.parts), config.n_theta, config.n_y,
                                              config.n_x)))
        n_keep = min(n_total, max(1, int(round(config.keep_fraction * n_total))))
        if config.max_samples is not None:
            n_keep = min(n_keep, config.max_samples)
        sizes = []
        if config.image_size is None:
            for b in inputs.backgrounds:
                img = cv2.imread(str(b), cv2.IMREAD_UNCHANGED)
                if img is not None:
                    sizes.append((img.shape[1], img.shape[0]))
        need = estimated_bytes(n_keep, sizes, config.image_size)
        free = check_disk(out, need, n_keep)
        say(f"writing {n_keep:,} samples (of {n_total:,} combinations): about {need / 1e6:,.0f} MB, "
            f"{free / 1e9:,.1f} GB free")
    report = synthesize(out, inputs.backgrounds, inputs.parts, view_size_m=inputs.view_size_m, camera=camera,
                      no_distortion=camera is None, config=config, interferents=inputs.interferents,
                      class_names=inputs.class_names, workers=workers or os.cpu_count() or 1, progress=True,
                      mp_context="spawn",  # fork after OpenCV (ROI extraction) ran can deadlock its pool
                      variant_info=inputs.variant_info(), warnings=inputs.warnings)
    return report, inputs
