"""Seed 001's per-model costs, for the bench: batch-1 milliseconds, the memory a loaded session adds, and
the HOG detector's time per frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from binpick.bench.timing import median_ms, rss_mb

__all__ = ["rss_mb", "session_memory_mb", "model_timings", "hog_timings"]



_MEMORY_PROBE = """
import sys
from pathlib import Path
import numpy as np
from binpick.bench.pose_hierarchy_timings import rss_mb
from binpick.models.predictor import Predictor
base = rss_mb()
pred = Predictor.load(Path(sys.argv[1]), threads=int(sys.argv[2]))
pred(np.zeros((1, *(pred.input_shape or (3, 64, 64))), np.float32))
print(rss_mb() - base)
"""


def session_memory_mb(model_dir: Path, threads: int = 1) -> float:
    """Resident memory (MB) that loading one model and one batch-1 call add to a fresh Python process
    (everything imported first), as the thesis's "memory used for loading the models"; NaN on failure."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(model_dir), str(threads)], capture_output=True,
                       text=True, timeout=300, check=False)
    try:
        return float(r.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return float("nan")


def model_timings(model_dirs: dict[str, Path], repeats: int, threads: int = 1,
                  memory: bool = True) -> dict[str, dict[str, float]]:
    """Per model folder: ``ms`` (median batch-1 ONNX Runtime call on a random input of its shape) and,
    with ``memory``, ``memory_mb`` (:func:`session_memory_mb`; a few seconds per model)."""
    from binpick.models.predictor import Predictor

    out = {}
    for name, d in model_dirs.items():
        pred = Predictor.load(Path(d), threads=threads)
        x = np.random.default_rng(0).random((1, *(pred.input_shape or (3, 64, 64))), dtype=np.float32)
        out[name] = {"ms": median_ms(lambda p=pred, x=x: p(x), repeats, warmup=3)}
        if memory:
            out[name]["memory_mb"] = session_memory_mb(Path(d), threads)
    return out


def hog_timings(detector_path: Path, frame: np.ndarray, repeats: int) -> dict[str, float]:
    """Median ms of one HOG detection on ``frame`` and on it resized to the thesis's 778×583."""
    import cv2

    from binpick.perception.hog_detector import detect, load_detector

    det = load_detector(detector_path)
    big = cv2.resize(frame, (778, 583), interpolation=cv2.INTER_LINEAR)
    return {"hog_ms": median_ms(lambda: detect(det, frame), repeats, warmup=1),
            "hog_ms_778x583": median_ms(lambda: detect(det, big), repeats, warmup=1),
            "frame": f"{frame.shape[1]}×{frame.shape[0]}"}
