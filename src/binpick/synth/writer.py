"""Per-sample files: PNG encoding and atomic (temp + rename) writes.

Each sample writes its image (and mask / instance map), then its label line to
``labels/NNNNNN.json`` *last*: the label file is the commit marker of the
sample, so a sample is done iff its label file and every file it names exist.
A rename is atomic, so an interrupted run never leaves a half-written file under
its final name. Per-sample files are not fsync'ed by default (``fsync=True``
to survive power loss, at a large throughput cost); the manifest and
``labels.jsonl`` go through :mod:`binpick.atomic_io` (fsync'ed).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.synth.config import SynthConfig

__all__ = ["png_params", "encode_png", "write_atomic", "label_line", "sample_paths", "sample_done"]


def png_params(cfg: SynthConfig, rgb: bool) -> list[int]:
    """OpenCV PNG parameters: zlib level ``cfg.png_compression``, SUB filter; Huffman-only
    strategy for RGB images when ``cfg.png_strategy == "huffman"`` (faster on noisy photos)."""
    strategy = cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY if (rgb and cfg.png_strategy == "huffman") \
        else cv2.IMWRITE_PNG_STRATEGY_DEFAULT
    return [cv2.IMWRITE_PNG_COMPRESSION, int(cfg.png_compression), cv2.IMWRITE_PNG_FILTER,
            cv2.IMWRITE_PNG_FILTER_SUB, cv2.IMWRITE_PNG_STRATEGY, strategy]


def encode_png(img: np.ndarray, params: list[int]) -> bytes:
    """PNG bytes of ``(H, W, 3)`` RGB uint8, ``(H, W)`` uint8 or ``(H, W)`` uint16."""
    arr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
    ok, buf = cv2.imencode(".png", arr, params)
    if not ok:
        raise OSError("PNG encoding failed")
    return buf.tobytes()


def write_atomic(path: Path, data: bytes, fsync: bool = False) -> None:
    """Write ``data`` to ``path`` via ``.NAME.PID.tmp`` in the same folder and a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def label_line(label: dict[str, Any]) -> bytes:
    """The canonical JSON line of a label (sorted keys, compact, ``\\n``-terminated)."""
    return (json.dumps(label, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n").encode()


def sample_paths(out_dir: Path, index: int, cfg: SynthConfig) -> dict[str, Path]:
    """Files of sample ``index``: always ``image`` and ``label``; ``mask`` / ``instances`` when on."""
    stem = f"{index:06d}"
    paths = {"image": out_dir / "images" / f"{stem}.png"}
    if cfg.masks_on:
        paths["mask"] = out_dir / "masks" / f"{stem}.png"
    if cfg.instances_on:
        paths["instances"] = out_dir / "instances" / f"{stem}.png"
    paths["label"] = out_dir / "labels" / f"{stem}.json"
    return paths


def sample_done(out_dir: Path, index: int, cfg: SynthConfig) -> bool:
    """True when every file of the sample exists (the label file is written last)."""
    return all(p.is_file() for p in sample_paths(out_dir, index, cfg).values())
