"""Tiny datasets in the ``binpick synth`` layout (bright discs, or grasp attempts on bars, on a noisy background), for
tests and smoke runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic

__all__ = ["draw_bar", "write_toy_dataset", "write_toy_grasp_dataset"]


def write_toy_dataset(out_dir: Path, n: int = 32, size: tuple[int, int] = (64, 64), seed: int = 0,
                      radius_px: float | None = None) -> Path:
    """Write ``n`` samples of ``size = (w, h)``: one disc per image, ``label_mn`` at its centre, class-1 mask.

    Same files and keys as a synth dataset of either level (``images/``, ``masks/``, ``labels.jsonl`` with
    ``file``, ``mask``, ``label_mn``, ``size``; ``manifest.json`` with ``complete``, ``classes``, ``fingerprint``).
    """
    out = Path(out_dir)
    w, h = size
    rng = np.random.default_rng(seed)
    r = radius_px or max(2.0, min(w, h) / 8)
    yy, xx = np.mgrid[0:h, 0:w]
    lines = []
    for i in range(n):
        u, v = rng.uniform(r, w - 1 - r), rng.uniform(r, h - 1 - r)
        disc = (xx - u) ** 2 + (yy - v) ** 2 <= r * r
        img = rng.integers(10, 70, (h, w, 3), dtype=np.uint8)
        img[disc] = (230, 200, 60)
        write_png_atomic(out / "images" / f"{i:06d}.png", img)
        write_png_atomic(out / "masks" / f"{i:06d}.png", disc.astype(np.uint8))
        lines.append(json.dumps({"index": i, "file": f"images/{i:06d}.png", "mask": f"masks/{i:06d}.png",
                                 "size": [w, h], "label_mn": [(u + 0.5) / w, (v + 0.5) / h], "class_ids": [1]}))
    write_bytes_atomic(out / "labels.jsonl", ("\n".join(lines) + "\n").encode())
    write_json_atomic(out / "manifest.json", {"format": "binpick-synth/1", "complete": True, "classes": {"1": "disc"},
                                              "fingerprint": f"toy-{n}-{w}x{h}-{seed}", "counts": {"samples": n}})
    return out


def draw_bar(size: int, angle_rad: float, length_px: float, width_px: float, center_px: tuple[float, float],
             rng: np.random.Generator) -> np.ndarray:
    """``(size, size, 3)`` uint8: a bright bar (long axis at ``angle_rad`` from ``+u`` towards ``+v``) on noise."""
    import cv2

    img = rng.integers(10, 70, (size, size, 3), dtype=np.uint8)
    d = np.array([np.cos(angle_rad), np.sin(angle_rad)])
    n = np.array([-d[1], d[0]])
    c = np.asarray(center_px, np.float64)
    corners = [c + sa * d * length_px / 2 + sb * n * width_px / 2 for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    shift = 4  # sub-pixel corners: cv2 takes fixed-point coordinates with 4 fractional bits
    pts = np.round(np.asarray(corners) * (1 << shift)).astype(np.int32)
    cv2.fillPoly(img, [pts], (230, 200, 60), lineType=cv2.LINE_8, shift=shift)
    return img


def write_toy_grasp_dataset(out_dir: Path, n: int = 400, size: int = 64, seed: int = 0, tolerance_deg: float = 20.0,
                            positive_share: float = 0.5) -> Path:
    """Write ``n`` grasp attempts on bars in the ``grasp`` training kind's format (:mod:`binpick.training.grasp_task`).

    Each patch shows a bar through (near) its centre at a random angle ``φ``; the tried attitude is a bin
    ``k`` (a grasp-perpendicular bin with probability ``positive_share``, else any bin) and ``theta_rad`` an
    angle inside it; the attempt succeeds when the jaws close within ``tolerance_deg`` of perpendicular to the
    bar, ``angle_difference(theta_rad, φ + 90°) <= tolerance_deg``. Labels: ``file``, ``angle_bin``,
    ``success``, ``theta_rad`` and the bar's ``bar_angle_rad``.
    """
    from binpick.perception.grasp_angles import (
        ANGLE_STEP_RAD,
        N_ANGLE_BINS,
        angle_difference_rad,
        angle_to_bin,
        bin_to_angle,
    )

    out = Path(out_dir)
    rng = np.random.default_rng(seed)
    tol = np.radians(tolerance_deg)
    lines = []
    for i in range(n):
        phi = float(rng.uniform(0, np.pi))
        c = (size - 1) / 2 + rng.uniform(-size / 16, size / 16, 2)
        img = draw_bar(size, phi, rng.uniform(0.55, 0.8) * size, rng.uniform(0.12, 0.2) * size, (c[0], c[1]), rng)
        good = np.flatnonzero(angle_difference_rad(bin_to_angle(np.arange(N_ANGLE_BINS)), phi + np.pi / 2) <= tol)
        k = int(rng.choice(good)) if rng.random() < positive_share and len(good) else int(rng.integers(N_ANGLE_BINS))
        theta = float(bin_to_angle(k) + rng.uniform(-0.45, 0.45) * ANGLE_STEP_RAD) % np.pi
        assert angle_to_bin(theta) == k
        ok = int(angle_difference_rad(theta, phi + np.pi / 2) <= tol)
        write_png_atomic(out / "images" / f"{i:06d}.png", img)
        lines.append(json.dumps({"file": f"images/{i:06d}.png", "angle_bin": k, "success": ok,
                                 "theta_rad": round(theta, 9), "bar_angle_rad": round(phi, 9)}))
    write_bytes_atomic(out / "labels.jsonl", ("\n".join(lines) + "\n").encode())
    write_json_atomic(out / "manifest.json", {"format": "binpick-synth/1", "complete": True, "kind": "grasp",
                                              "fingerprint": f"toy-grasp-{n}-{size}-{seed}", "counts": {"samples": n}})
    return out
