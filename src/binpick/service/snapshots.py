"""Recorded cycles: each look of the service saved as a folder, newest ``keep`` kept.

Folder format (``<root>/<look_id:08d>/``; written under a temporary name, then renamed, so a folder that
exists is complete)::

    rgb.png, depth.npy, camera.yaml, [depth_camera.yaml,] pose.yaml, frame.json
                       the frame (binpick.cell.frame_folder: lossless colour, float32 depth in metres,
                       OpenCV intrinsics, T_base_camera)
    cell.json          the cell's description (cameras, tool, bin, tray)
    look.json          recipe, time, camera, T_base_tool at capture, status, timings (ms), the candidates
                       in the order perception gave them, and the picks handed out with their outcomes

``look.json`` is rewritten (atomically) as the robot reports outcomes. :func:`read_snapshot` reads a folder
back into a :class:`~binpick.cell.interface.Frame` and its records (``binpick replay``).
"""

from __future__ import annotations

import json
import os
import shutil
import threading
from dataclasses import dataclass
from pathlib import Path

from binpick.atomic_io import write_json_atomic
from binpick.cell.description import CellDescription, description_from_dict, description_to_dict
from binpick.cell.frame_folder import read_frame_folder, write_frame_folder
from binpick.cell.interface import Frame
from binpick.errors import ConfigError

__all__ = ["SnapshotStore", "Snapshot", "read_snapshot", "snapshot_folders"]


class SnapshotStore:
    """Writes one folder per look under ``root`` and keeps the newest ``keep`` (thread-safe)."""

    def __init__(self, root: Path, keep: int = 200) -> None:
        if keep < 1:
            raise ConfigError(f"snapshots: keep must be >= 1, got {keep}")
        self.root, self.keep = Path(root), int(keep)
        self.root.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()

    def folder(self, look_id: int) -> Path:
        return self.root / f"{look_id:08d}"

    def save(self, look_id: int, frame: Frame, description: CellDescription, look: dict) -> Path:
        """Write the look's folder (atomically) and drop the oldest beyond ``keep``; returns the folder."""
        final = self.folder(look_id)
        tmp = self.root / f".tmp-{look_id:08d}-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        write_frame_folder(tmp, frame)
        write_json_atomic(tmp / "cell.json", description_to_dict(description))
        write_json_atomic(tmp / "look.json", look)
        with self._lock:
            shutil.rmtree(final, ignore_errors=True)
            os.replace(tmp, final)
            self._retain()
        return final

    def update(self, look_id: int, look: dict) -> None:
        """Rewrite a saved look's ``look.json`` (no-op when retention already removed the folder)."""
        folder = self.folder(look_id)
        with self._lock:
            if folder.is_dir():
                write_json_atomic(folder / "look.json", look)

    def _retain(self) -> None:
        folders = snapshot_folders(self.root)
        for old in folders[:-self.keep]:
            shutil.rmtree(old, ignore_errors=True)


def snapshot_folders(root: Path) -> list[Path]:
    """The complete snapshot folders under ``root`` (or ``root`` itself when it is one), oldest first."""
    root = Path(root)
    if (root / "look.json").is_file():
        return [root]
    if not root.is_dir():
        raise ConfigError(f"snapshot folder {root} does not exist; the service records them under its run folder")
    return sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and (p / "look.json").is_file())


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One recorded look: the frame, the cell's description, and ``look.json``."""

    folder: Path
    frame: Frame
    description: CellDescription
    look: dict


def read_snapshot(folder: Path) -> Snapshot:
    """Read a snapshot folder; raises ConfigError naming the folder and what is wrong."""
    folder = Path(folder)
    try:
        look = json.loads((folder / "look.json").read_text())
        description = description_from_dict(json.loads((folder / "cell.json").read_text()))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"snapshot {folder} is incomplete or damaged ({e}); the service writes whole folders, "
                          "so it was changed after") from None
    return Snapshot(folder, read_frame_folder(folder), description, look)
