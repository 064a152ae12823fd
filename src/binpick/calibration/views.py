"""Loading calibration photos and finding the board in each, skipping bad ones.

An image source is a file path or an already loaded ``(H, W)`` / ``(H, W, 3)``
BGR uint8 array (named ``image[i]`` in reports).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.calibration.board import check_board, find_board_corners

__all__ = ["ImageSource", "SkippedView", "BoardView", "source_name", "load_gray", "detect_board_views"]

ImageSource = str | os.PathLike | np.ndarray


@dataclass(frozen=True)
class SkippedView:
    """A photo that was not used, and why (one line)."""

    name: str
    reason: str


@dataclass(frozen=True, eq=False)
class BoardView:
    """The board found in one photo.

    Attributes:
        index: position of the photo in the input list.
        name: file path as given, or ``image[i]`` for arrays.
        corners_px: ``(cols*rows, 2)`` float64 pixels ``(u, v)`` in OpenCV order.
        image_size: ``(width, height)`` in pixels.
    """

    index: int
    name: str
    corners_px: np.ndarray
    image_size: tuple[int, int]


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
    sources: Sequence[ImageSource], board_cols_rows: tuple[int, int]
) -> tuple[list[BoardView | None], list[SkippedView]]:
    """Find the board in every photo.

    Every photo must have the size of the first readable one; others are skipped.

    Args:
        sources: file paths or BGR/grey uint8 arrays.
        board_cols_rows: inner corners ``(cols, rows)``.

    Returns:
        ``(views, skipped)``: ``views[i]`` is the :class:`BoardView` of
        ``sources[i]`` or None where it was skipped; ``skipped`` lists those
        with the reason, in input order.
    """
    cols, rows = check_board(board_cols_rows)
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
        corners = find_board_corners(gray, (cols, rows))
        if corners is None:
            views.append(None)
            skipped.append(SkippedView(name, f"{cols}x{rows} board not found"))
            continue
        size = this_size
        views.append(BoardView(i, name, corners, this_size))
    return views, skipped
