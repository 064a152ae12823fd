"""A folder of recorded frames replayed as a camera source: each grab returns the next frame folder's
images (:mod:`binpick.cell.frame_folder`, oldest first by name), starting again after the last."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path

from binpick.cell.frame_folder import is_frame_folder, read_frame_folder
from binpick.cell.hardware.camera_source import Grab
from binpick.cell.interface import Frame
from binpick.errors import ConfigError

__all__ = ["FolderCamera", "frame_folders"]


def frame_folders(root: Path) -> list[Path]:
    """The frame folders under ``root`` (or ``root`` itself), oldest first by name."""
    root = Path(root)
    if is_frame_folder(root):
        return [root]
    if not root.is_dir():
        raise ConfigError(f"frame folder {root} does not exist")
    found = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and is_frame_folder(p))
    if not found:
        raise ConfigError(f"{root} holds no frame folders (each needs rgb.png and camera.yaml)")
    return found


class FolderCamera:
    """Recorded frame folders, replayed in order and cycling.

    Args:
        folders: the frame folders (e.g. :func:`frame_folders`), replayed in this order.
    """

    def __init__(self, folders: Sequence[Path]) -> None:
        if not folders:
            raise ConfigError("a folder camera needs at least one frame folder")
        self._folders = [Path(f) for f in folders]
        self._next = 0
        self._lock = threading.Lock()
        self._has_depth = (self._folders[0] / "depth.npy").is_file()

    @property
    def has_depth(self) -> bool:
        return self._has_depth

    def own_intrinsics(self):
        """The first frame's recorded intrinsics."""
        return read_frame_folder(self._folders[0]).intrinsics

    def next_frame(self) -> Frame:
        """The next recorded frame whole, with its recorded camera model and pose."""
        with self._lock:
            folder = self._folders[self._next]
            self._next = (self._next + 1) % len(self._folders)
        return read_frame_folder(folder)

    def grab(self) -> Grab:
        frame = self.next_frame()
        return Grab(frame.rgb, frame.depth_m)

    def close(self) -> None:
        """Nothing is held open."""
