"""Throughput of the dataset synthesis on synthetic in-memory inputs (for ``binpick bench``)."""

from __future__ import annotations

import os
import platform
import shutil
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.synth.config import series1_config, series2_config
from binpick.synth.dataset import synthesize
from binpick.synth.inputs import PartSpec

__all__ = ["bench_inputs", "bench_synthesis"]


def bench_inputs(width: int = 640, height: int = 480, part_px: int = 120, noise_sigma: float = 4.0,
                 seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A photo-like ``(height, width, 3)`` background (gradient + texture + sensor noise σ DN)
    and a ``(part_px, part_px, 4)`` RGBA part (a bored disc with a tab)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    base = np.stack([90 + 60 * xx / width, 100 + 40 * yy / height, 80 + 30 * (xx + yy) / (width + height)], -1)
    texture = cv2.GaussianBlur(rng.normal(0, 12, (height, width, 1)).astype(np.float32), (0, 0), 3)[..., None]
    bg = base + texture + rng.normal(0, noise_sigma, (height, width, 3)).astype(np.float32)
    part = np.zeros((part_px, part_px, 4), np.uint8)
    c = part_px // 2
    cv2.circle(part, (c, c), int(part_px * 0.42), (200, 60, 40, 255), -1, cv2.LINE_AA)
    cv2.rectangle(part, (c - 8, 2), (c + 8, c), (200, 60, 40, 255), -1)
    cv2.circle(part, (c, c), int(part_px * 0.12), (0, 0, 0, 0), -1, cv2.LINE_AA)
    return np.clip(bg, 0, 255).astype(np.uint8), part


def bench_synthesis(workers: int | None = None, n_series1: int = 2400, n_series2: int = 600,
                    n_series1_1proc: int = 600, png_strategy: str = "huffman",
                    tmp_dir: str | Path | None = None) -> dict[str, Any]:
    """Images per second of series 1 (256×256) and series 2 (640×480) written to a temp dir.

    Args:
        workers: processes for the "all cores" numbers (default ``os.cpu_count()``).
        n_series1, n_series2, n_series1_1proc: images per measurement (≤ 2,400 / 600 / 2,400).
        png_strategy: ``"default"`` or ``"huffman"`` (see :class:`SynthConfig`).
        tmp_dir: where to write (deleted afterwards); default a system temp dir.

    Returns:
        ``series1_img_per_s`` (all cores), ``series2_img_per_s``, ``series1_img_per_s_1proc``,
        plus the settings and machine.
    """
    workers = workers or os.cpu_count() or 1
    bg, part = bench_inputs()
    parts = [PartSpec(part, 1, (0.06, 0.06), "disc")]
    view = (0.64, 0.48)
    root = Path(tempfile.mkdtemp(prefix="binpick-synth-bench-", dir=tmp_dir))
    runs = {
        "series1_img_per_s": (series1_config(max_samples=n_series1, png_strategy=png_strategy), workers),
        "series1_img_per_s_1proc": (series1_config(max_samples=n_series1_1proc, png_strategy=png_strategy), 1),
        "series2_img_per_s": (series2_config(max_samples=n_series2, png_strategy=png_strategy), workers),
    }
    out: dict[str, Any] = {}
    try:
        for key, (cfg, w) in runs.items():
            rep = synthesize(root / key, [bg], parts, view_size_m=view, no_distortion=True, config=cfg, workers=w)
            out[key] = round(rep.n_rendered / rep.seconds, 1)
            out[key.replace("img_per_s", "images")] = rep.n_rendered
    finally:
        shutil.rmtree(root, ignore_errors=True)
    out.update({"workers": workers, "background_px": [bg.shape[1], bg.shape[0]], "part_px": part.shape[0],
                "png_compression": 1, "png_strategy": png_strategy, "cpu_count": os.cpu_count(),
                "machine": platform.processor() or platform.machine(), "note": "includes setup, merge and manifest"})
    return out
