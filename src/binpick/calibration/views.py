"""Loading calibration photos and finding the target in each, skipping bad ones.

An image source is a file path or an already loaded ``(H, W)`` / ``(H, W, 3)``
BGR uint8 array (named ``image[i]`` in reports). The target is a chessboard
``(cols, rows)`` or any :class:`~binpick.calibration.target.TargetSpec`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.calibration.target import TargetSpec, as_target, target_object_points
from binpick.calibration.target_detection import detect_target

__all__ = ["ImageSource", "SkippedView", "BoardView", "source_name", "load_gray", "detect_board_views"]

ImageSource = str | os.PathLike | np.ndarray


@dataclass(frozen=True)
class SkippedView:
    """A photo that was not used, and why (one line)."""

    name: str
    reason: str


@dataclass(frozen=True, eq=False)
class BoardView:
    """The target found in one photo.

    Attributes:
        index: position of the photo in the input list.
        name: file path as given, or ``image[i]`` for arrays.
        corners_px: ``(N, 2)`` float64 pixels ``(u, v)`` of the points found; a whole
            chessboard or circle grid has ``N = cols*rows`` in OpenCV order.
        image_size: ``(width, height)`` in pixels.
        ids: ``(N,)`` point ids (rows of :func:`~binpick.calibration.target.target_object_points`),
            or None for the whole target in order (``0..N-1``).
    """

    index: int
    name: str
    corners_px: np.ndarray
    image_size: tuple[int, int]
    ids: np.ndarray | None = None

    def point_ids(self) -> np.ndarray:
        """``(N,)`` point ids (``0..N-1`` when :attr:`ids` is None)."""
        return np.arange(len(self.corners_px)) if self.ids is None else np.asarray(self.ids)

    def object_points(self, target: TargetSpec) -> np.ndarray:
        """``(N, 3)`` target-frame positions (metres) of this view's points."""
        return target_object_points(target)[self.point_ids()]


def source_name(source: ImageSource, index: int) -> str:
    """The name a photo is reported under: its path, or ``image[index]`` for an array."""
    return f"image[{index}]" if isinstance(source, np.ndarray) else str(source)


def load_gray(source: ImageSource) -> tuple[np.ndarray | None, str]:
    """A photo as a grey uint8 image, or ``(None, reason)`` when it cannot be used."""
    if isinstance(source, np.ndarray):
        img = source
        if img.ndim == 3 and img.shape[2] == 3:
            img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_BGR2GRAY)
        if img.ndim != 2 or img.size == 0 or img.dtype != np.uint8:
            return None, f"not an (H, W) or (H, W, 3) uint8 image (shape {img.shape}, dtype {img.dtype})"
        return np.ascontiguousarray(img), ""
    path = Path(source)
    if not path.is_file():
        return None, "file not found"
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None or img.size == 0:
        return None, "unreadable image (not a format OpenCV can decode)"
    return img, ""


def detect_board_views(
    sources: Sequence[ImageSource], board_cols_rows: tuple[int, int] | TargetSpec
) -> tuple[list[BoardView | None], list[SkippedView]]:
    """Find the target in every photo.

    Every photo must have the size of the first readable one; others are skipped.

    Args:
        sources: file paths or BGR/grey uint8 arrays.
        board_cols_rows: a chessboard's inner corners ``(cols, rows)``, or a :class:`TargetSpec`
            (a ChArUco view may show part of the board).

    Returns:
        ``(views, skipped)``: ``views[i]`` is the :class:`BoardView` of
        ``sources[i]`` or None where it was skipped; ``skipped`` lists those
        with the reason, in input order.
    """
    target = as_target(board_cols_rows, None if isinstance(board_cols_rows, TargetSpec) else 1.0)
    views: list[BoardView | None] = []
    skipped: list[SkippedView] = []
    size: tuple[int, int] | None = None
    for i, src in enumerate(sources):
        name = source_name(src, i)
        gray, reason = load_gray(src)
        if gray is None:
            views.append(None)
            skipped.append(SkippedView(name, reason))
            continue
        this_size = (int(gray.shape[1]), int(gray.shape[0]))
        if size is not None and this_size != size:
            views.append(None)
            skipped.append(SkippedView(name, f"size {this_size[0]}x{this_size[1]} differs from {size[0]}x{size[1]}"))
            continue
        found, why = detect_target(gray, target)
        if found is None:
            views.append(None)
            skipped.append(SkippedView(name, why))
            continue
        size = this_size
        ids = None if len(found.ids) == target.point_count else found.ids
        views.append(BoardView(i, name, found.image_points_px, this_size, ids))
    return views, skipped
