"""Bookkeeping shared by the capture folders: fingerprints, claiming a folder, plain-data helpers.

Every capture folder holds ``fingerprint.json``: a hash of what made it (the
capture config, the cell's record, the format and version). A run into a folder
of another fingerprint is refused; a run into one of the same fingerprint
resumes where it stopped (each sample's own file is its resume marker).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["Say", "Progress", "fingerprint", "claim_folder", "cell_record", "intrinsics_dict", "rounded",
           "check_range", "check_lights"]

Say = Callable[[str], None]
"""A one-line message to the user."""
Progress = Callable[[int, int], None]
"""``progress(done, total)`` after each sample (or scene)."""


def fingerprint(record: dict[str, Any]) -> str:
    """16 hex digits of the SHA-256 of ``record`` as sorted JSON (non-JSON values as their ``str``)."""
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def claim_folder(out: Path, fp: str, subdirs: Sequence[str], what: str = "captures") -> None:
    """Make ``out`` and its ``subdirs`` and write ``fingerprint.json``; DatasetError when ``out`` holds
    ``what`` of another fingerprint (another configuration)."""
    f = out / "fingerprint.json"
    if f.is_file() and json.loads(f.read_text()).get("fingerprint") != fp:
        raise DatasetError(f"{out} holds {what} of another configuration: use a new folder or delete it")
    for sub in subdirs:
        (out / sub).mkdir(parents=True, exist_ok=True)
    write_json_atomic(f, {"fingerprint": fp})


def cell_record(workcell: Workcell) -> dict[str, object]:
    """What the cell of a capture is, for its manifest and fingerprint: the stager's identity (what its
    scenes are built from) where there is one, else the cell's own description (cameras, tool, bin, tray)."""
    if workcell.stager is not None:
        return workcell.stager.identity()
    return workcell.cell.describe().identity()


def intrinsics_dict(intr: CameraIntrinsics) -> dict[str, Any]:
    """A camera model as the labels store it: size, focal lengths, principal point (px), distortion."""
    return {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy, "cx": intr.cx,
            "cy": intr.cy, "dist": list(intr.dist)}


def rounded(a: np.ndarray, digits: int = 9) -> list:
    """``a`` as nested lists of floats rounded to ``digits`` decimals (labels stay stable across platforms)."""
    return np.round(np.asarray(a, np.float64), digits).tolist()


def check_range(name: str, lo_hi: tuple[float, float], low: float, high: float) -> None:
    """ConfigError unless ``lo_hi`` is ``(lo, hi)`` with ``low <= lo <= hi <= high``."""
    lo, hi = lo_hi
    if not (low <= lo <= hi <= high):
        raise ConfigError(f"{name} must be (low, high) with {low} <= low <= high <= {high}, got {lo_hi}")


def check_lights(lights: tuple[str, ...], presets: tuple[str, ...] | None = None) -> None:
    """ConfigError when ``lights`` is empty; UnknownNameError when one is not in ``presets`` (the stager's
    :attr:`~binpick.collect.stager.Stager.light_presets`; None checks only that there is one)."""
    if not lights:
        raise ConfigError("at least one light preset is needed in lights (e.g. strong)")
    for light in lights if presets is not None else ():
        if light not in presets:
            raise UnknownNameError("light preset", light, presets)
