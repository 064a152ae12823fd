"""The attempt log: every candidate the loop tried, with its image crop, its summary and its outcome.

It is what learning from failures trains on: seed 003 learns grasp angles from
the robot's own attempts, and every recipe's attempts can be read back the
same way. The log is an :class:`~binpick.pipeline.observer.Observer`, so it
sees the run and cannot steer it. It keeps nothing an observer scored from
ground truth (``AttemptRecord.scores``): only what the cell showed and what
the loop did.

Layout of the folder::

    attempts.jsonl              one JSON object per line, one line per attempt record
    crops/<run>_<index>_rgb.png        the colour crop around the candidate (uint8 RGB)
    crops/<run>_<index>_depth_mm.png   the depth crop, 16-bit millimetres, 0 = hole (cameras with depth)

A line holds the record (:meth:`AttemptRecord.to_dict` less ``scores``) plus
``run`` (the run's id), ``features`` (the candidate's scalar extras when the loop selected it,
:func:`candidate_features`), ``camera``, ``uv_px`` (the candidate's point projected
into that camera, or None), ``crop_box_px`` ``[x0, y0, x1, y1]`` in the frame
(None when the point is outside it) and the crop files' names. Lines are
appended whole, one ``write`` each, and flushed to disk, so a crash loses at
most the line being written. :func:`read_attempt_log` skips such a torn or
corrupt line and counts it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_png_atomic
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.errors import DatasetError
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.observer import Observer
from binpick.pipeline.record import AttemptRecord
from binpick.pipeline.stages import Perception

__all__ = ["AttemptLog", "AttemptLogContents", "LOG_FILE", "candidate_features", "crop_around", "read_attempt_log"]

LOG_FILE = "attempts.jsonl"
CROPS = "crops"


def crop_around(image: np.ndarray, uv_px: np.ndarray, size_px: int) -> tuple[np.ndarray, list[int]] | None:
    """The ``size_px`` × ``size_px`` window of ``image`` centred on pixel ``uv_px`` (u right, v down),
    zero-padded where it leaves the image, and its box ``[x0, y0, x1, y1]`` in the image (``x1``, ``y1``
    exclusive, possibly outside it); None when ``uv_px`` itself is outside the image or not finite."""
    h, w = image.shape[:2]
    u, v = float(uv_px[0]), float(uv_px[1])
    if not (np.isfinite(u) and np.isfinite(v) and 0 <= u < w and 0 <= v < h):
        return None
    x0, y0 = int(np.floor(u)) - size_px // 2, int(np.floor(v)) - size_px // 2
    out = np.zeros((size_px, size_px) + image.shape[2:], image.dtype)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + size_px, w), min(y0 + size_px, h)
    out[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = image[sy0:sy1, sx0:sx1]
    return out, [x0, y0, x0 + size_px, y0 + size_px]


def _pixel_of(frame: Frame, point_base_m: np.ndarray, depth: bool = False) -> np.ndarray | None:
    P_camera = transform_points(invert_T(frame.T_base_camera), np.asarray(point_base_m, float)[None])
    if not P_camera[0, 2] > 0:
        return None  # behind the camera
    intr = depth_intrinsics(frame) if depth else frame.intrinsics
    return project_points(P_camera, intr)[0]


def _frame_for(frames: tuple[Frame, ...], candidate: Mapping[str, object]) -> Frame | None:
    """The frame of the candidate's camera; else the first with depth, else the first; None without frames."""
    for choice in ([f for f in frames if f.camera == candidate.get("camera")],
                   [f for f in frames if f.depth_m is not None], list(frames)):
        if choice:
            return choice[0]
    return None


def candidate_features(candidate: Candidate) -> dict[str, object]:
    """The candidate's scalar extras (numbers and flags, e.g. a suction site's ``ring_share``), as the
    stage that proposed it measured them: what a learned scoring of candidates can use."""
    out: dict[str, object] = {}
    for key, value in candidate.extras.items():
        if isinstance(value, (bool, np.bool_)):
            out[key] = bool(value)
        elif isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value):
            out[key] = value.item() if isinstance(value, np.generic) else value
    return out


class AttemptLog(Observer):
    """Appends every attempt record of a run to ``folder`` (see the module docstring).

    Args:
        folder: created if needed; an existing log is appended to (several runs, several bins).
        run_id: names this run's lines and crops, e.g. ``"bin003"``; unique per run in one folder.
        crop_px: side of the square crops, in the frame's pixels.
    """

    def __init__(self, folder: Path, run_id: str, crop_px: int = 96) -> None:
        if crop_px < 8:
            raise ValueError(f"crop_px must be at least 8 pixels, got {crop_px}")
        if not run_id or any(c in run_id for c in "/\\\n"):
            raise ValueError(f"run_id must be a non-empty name without slashes, got {run_id!r}")
        self.folder, self.run_id, self.crop_px = Path(folder), run_id, int(crop_px)
        (self.folder / CROPS).mkdir(parents=True, exist_ok=True)
        self._frames: tuple[Frame, ...] = ()
        self._features: dict[str, object] = {}
        self.lines = 0

    def on_perceived(self, perception: Perception) -> None:
        self._frames = tuple(perception.frames)

    def on_select(self, candidate: Candidate) -> None:
        self._features = candidate_features(candidate)
        return None

    def on_record(self, record: AttemptRecord) -> None:
        entry = {k: v for k, v in record.to_dict().items() if k != "scores"}
        entry.update(run=self.run_id, features=self._features, camera=None, uv_px=None, crop_box_px=None,
                     rgb_crop=None, depth_crop=None)
        self._features = {}
        frame = _frame_for(self._frames, record.candidate)
        point = record.candidate.get("point_base_m")
        if frame is not None and point is not None:
            entry.update(self._crops(frame, np.asarray(point, float), record.index))
        line = json.dumps(entry, default=_plain) + "\n"
        with open(self.folder / LOG_FILE, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.lines += 1
        return None

    def _crops(self, frame: Frame, point_base_m: np.ndarray, index: int) -> dict[str, object]:
        out: dict[str, object] = {"camera": frame.camera}
        uv = _pixel_of(frame, point_base_m)
        if uv is None:
            return out
        out["uv_px"] = [round(float(uv[0]), 2), round(float(uv[1]), 2)]
        rgb = crop_around(frame.rgb, uv, self.crop_px)
        if rgb is None:
            return out
        stem = f"{self.run_id}_{index:06d}"
        out["crop_box_px"] = rgb[1]
        write_png_atomic(self.folder / CROPS / f"{stem}_rgb.png", rgb[0])
        out["rgb_crop"] = f"{CROPS}/{stem}_rgb.png"
        if frame.depth_m is not None:
            uv_d = _pixel_of(frame, point_base_m, depth=True)
            scale = frame.depth_m.shape[1] / frame.rgb.shape[1]  # a separate depth sensor has fewer pixels
            depth = None if uv_d is None else crop_around(frame.depth_m, uv_d, max(8, round(self.crop_px * scale)))
            if depth is not None:
                d = np.nan_to_num(depth[0], nan=0.0, posinf=0.0, neginf=0.0)
                write_png_atomic(self.folder / CROPS / f"{stem}_depth_mm.png",
                                 np.clip(np.round(d * 1000.0), 0, 65535).astype(np.uint16))
                out["depth_crop"] = f"{CROPS}/{stem}_depth_mm.png"
        return out


def _plain(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON data")


@dataclass(frozen=True)
class AttemptLogContents:
    """What :func:`read_attempt_log` found: the entries in file order, and the lines it skipped."""

    entries: tuple[dict, ...]
    skipped_lines: int


def read_attempt_log(folder: Path) -> AttemptLogContents:
    """The entries of ``folder``'s attempt log; a torn or corrupt line is skipped and counted.

    Raises:
        DatasetError: the folder holds no attempt log.
    """
    path = Path(folder) / LOG_FILE
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise DatasetError(f"{path} does not exist: run with an attempt log first") from None
    entries, skipped = [], 0
    for line in text.splitlines():
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except ValueError:
            skipped += 1
            continue
        if isinstance(entry, dict) and "success" in entry and "candidate" in entry:
            entries.append(entry)
        else:
            skipped += 1
    return AttemptLogContents(tuple(entries), skipped)
