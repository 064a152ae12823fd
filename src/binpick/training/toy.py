"""A tiny dataset in the ``binpick synth`` layout (bright discs on a noisy background), for tests and smoke runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic

__all__ = ["write_toy_dataset"]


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
