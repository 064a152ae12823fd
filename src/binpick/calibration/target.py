"""Calibration targets: chessboard, ChArUco board, symmetric and asymmetric circle grids.

One frozen :class:`TargetSpec` names the target; :func:`target_object_points`
gives every detectable point of it in the target frame (metres, ``z = 0``),
indexed by the point ids that detection reports.

What ``cols``, ``rows`` and ``pitch_m`` count, per kind (each as OpenCV counts it):

* ``chessboard``: inner corners per row and per column (``patternSize``), the
  square side. Target frame: origin at the first inner corner, x along a row.
* ``charuco``: *squares* per row and per column (``cv2.aruco.CharucoBoard``'s
  ``size``), the square side; ``marker_m`` is the ArUco marker side and
  ``dictionary`` its dictionary (``DICT_5X5_100``…). Points are the
  ``(cols-1)*(rows-1)`` inner corners, ids as OpenCV's; target frame: origin at
  the board's outer top-left corner, x along a row, y down the board image.
* ``circles``: circles per row and per column, the centre-to-centre distance.
  Target frame: origin at the first circle's centre.
* ``acircles``: OpenCV's asymmetric grid, ``cols`` circles per row and
  ``rows`` rows, every other row shifted by half a row spacing; circle ``(i, j)``
  (row i, column j) sits at ``((2j + i mod 2)·pitch_m, i·pitch_m)``: ``pitch_m``
  is the row spacing, half the distance between neighbours of one row.

Chessboards and circle grids are found whole or not at all; a ChArUco board
may be partly hidden (any :data:`MIN_CHARUCO_CORNERS` or more non-collinear
corners make a view).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.board import board_object_points
from binpick.errors import ConfigError, UnknownNameError

__all__ = [
    "TARGET_KINDS", "ARUCO_DICTIONARIES", "DEFAULT_DICTIONARY", "MIN_CHARUCO_CORNERS", "TargetSpec",
    "as_target", "target_object_points", "target_extent_m", "charuco_board", "aruco_dictionary",
]

#: The target kinds :class:`TargetSpec` knows.
TARGET_KINDS = ("chessboard", "charuco", "circles", "acircles")
#: ArUco dictionaries by OpenCV name (``DICT_4X4_50`` … ``DICT_APRILTAG_36h11``).
ARUCO_DICTIONARIES: dict[str, int] = {k: int(getattr(cv2.aruco, k)) for k in dir(cv2.aruco) if k.startswith("DICT_")}
DEFAULT_DICTIONARY = "DICT_5X5_100"
#: Fewest ChArUco corners a view must show (and not all on one line) to be used.
MIN_CHARUCO_CORNERS = 6


@dataclass(frozen=True)
class TargetSpec:
    """A calibration target (see the module docstring for what each count means per kind).

    Attributes:
        kind: one of :data:`TARGET_KINDS`.
        cols, rows: counts along a row and along a column.
        pitch_m: square side (chessboard, ChArUco) or circle spacing (circle grids), metres.
        marker_m: ChArUco marker side in metres (required for ``charuco``, smaller than ``pitch_m``).
        dictionary: ChArUco marker dictionary, one of :data:`ARUCO_DICTIONARIES`.
    """

    kind: str = "chessboard"
    cols: int = 9
    rows: int = 6
    pitch_m: float = 0.025
    marker_m: float | None = None
    dictionary: str = DEFAULT_DICTIONARY

    def __post_init__(self) -> None:
        if self.kind not in TARGET_KINDS:
            raise UnknownNameError("calibration target", self.kind, TARGET_KINDS)
        try:
            cols, rows = int(self.cols), int(self.rows)
        except (TypeError, ValueError):
            raise ConfigError(f"target cols, rows must be integers, got {self.cols!r}, {self.rows!r}") from None
        least = 3 if self.kind == "charuco" else 2
        if cols < least or rows < least:
            unit = "squares" if self.kind == "charuco" else ("circles" if "circles" in self.kind else "inner corners")
            raise ConfigError(f"a {self.kind} target needs at least {least}x{least} {unit}, got {cols}x{rows}")
        object.__setattr__(self, "cols", cols)
        object.__setattr__(self, "rows", rows)
        if not (np.isfinite(self.pitch_m) and float(self.pitch_m) > 0.0):
            raise ConfigError(f"target pitch_m must be a positive length in metres, got {self.pitch_m!r}")
        object.__setattr__(self, "pitch_m", float(self.pitch_m))
        if self.kind == "charuco":
            if self.marker_m is None or not (0.0 < float(self.marker_m) < self.pitch_m):
                raise ConfigError(f"a ChArUco target needs marker_m, the marker side in metres, between 0 and the "
                                  f"square side {self.pitch_m}; got {self.marker_m!r}")
            object.__setattr__(self, "marker_m", float(self.marker_m))
            if self.dictionary not in ARUCO_DICTIONARIES:
                raise UnknownNameError("ArUco dictionary", self.dictionary, ARUCO_DICTIONARIES)
            n_markers = (cols * rows) // 2
            size = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[self.dictionary]).bytesList.shape[0]
            if n_markers > size:
                raise ConfigError(f"a {cols}x{rows} ChArUco board needs {n_markers} markers but {self.dictionary} "
                                  f"has {size}; pick a larger dictionary (e.g. DICT_5X5_250)")

    @property
    def board(self) -> tuple[int, int]:
        """``(cols, rows)``."""
        return self.cols, self.rows

    @property
    def allows_partial(self) -> bool:
        """True when a view may show only part of the target (ChArUco)."""
        return self.kind == "charuco"

    @property
    def point_count(self) -> int:
        """Number of detectable points of the whole target."""
        if self.kind == "charuco":
            return (self.cols - 1) * (self.rows - 1)
        return self.cols * self.rows

    def describe(self) -> str:
        """A short name, e.g. ``9x6 chessboard`` or ``8x6 charuco (DICT_5X5_100)``."""
        extra = f" ({self.dictionary})" if self.kind == "charuco" else ""
        return f"{self.cols}x{self.rows} {self.kind}{extra}"


def as_target(board: tuple[int, int] | TargetSpec, square_m: float | None = None) -> TargetSpec:
    """The :class:`TargetSpec` of a ``(cols, rows)`` chessboard (with ``square_m``) or of a spec.

    Args:
        board: inner corners ``(cols, rows)`` of a chessboard, or a :class:`TargetSpec`.
        square_m: square side in metres for a chessboard tuple (default 0.025); with a
            spec, None or the spec's own ``pitch_m``.

    Raises:
        ConfigError: ``square_m`` disagrees with the spec's pitch, or the board is invalid.
    """
    if isinstance(board, TargetSpec):
        if square_m is not None and abs(float(square_m) - board.pitch_m) > 1e-12:
            raise ConfigError(f"square_m {square_m} disagrees with the target's pitch_m {board.pitch_m}; "
                              "give the size in the TargetSpec only")
        return board
    try:
        cols, rows = (int(v) for v in board)
    except (TypeError, ValueError):
        raise ConfigError(f"board must be (cols, rows) inner corners or a TargetSpec; got {board!r}") from None
    return TargetSpec("chessboard", cols, rows, 0.025 if square_m is None else float(square_m))


def target_object_points(spec: TargetSpec) -> np.ndarray:
    """Every detectable point of the target, indexed by point id.

    Returns:
        ``(spec.point_count, 3)`` float64 target-frame points, metres, ``z = 0``, in
        OpenCV's detection order (chessboard, circle grids) or by ChArUco corner id.
    """
    if spec.kind == "chessboard":
        return board_object_points(spec.cols, spec.rows, spec.pitch_m)
    if spec.kind == "charuco":
        return np.asarray(charuco_board(spec).getChessboardCorners(), dtype=np.float64).reshape(-1, 3)
    i, j = np.mgrid[0:spec.rows, 0:spec.cols]  # row i, column j; row by row, column fastest
    i, j = i.ravel().astype(np.float64), j.ravel().astype(np.float64)
    x = j if spec.kind == "circles" else 2.0 * j + (i % 2)
    return np.column_stack([x * spec.pitch_m, i * spec.pitch_m, np.zeros(len(i))])


def target_extent_m(spec: TargetSpec) -> tuple[float, float, float, float]:
    """The printed pattern's rectangle ``(x0, y0, x1, y1)`` in the target frame, metres.

    Chessboard: its outer squares; ChArUco: the whole board; circle grids: the
    circle centres' bounding box grown by one pitch (circles and a white rim).
    """
    p = spec.pitch_m
    if spec.kind == "chessboard":
        return -p, -p, spec.cols * p, spec.rows * p
    if spec.kind == "charuco":
        return 0.0, 0.0, spec.cols * p, spec.rows * p
    obj = target_object_points(spec)
    lo, hi = obj[:, :2].min(axis=0) - p, obj[:, :2].max(axis=0) + p
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined ArUco dictionary ``name`` (e.g. ``DICT_5X5_100``)."""
    if name not in ARUCO_DICTIONARIES:
        raise UnknownNameError("ArUco dictionary", name, ARUCO_DICTIONARIES)
    return cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[name])


@functools.lru_cache(maxsize=16)
def charuco_board(spec: TargetSpec) -> cv2.aruco.CharucoBoard:
    """The ``cv2.aruco.CharucoBoard`` of a ``charuco`` spec (cached; do not modify it)."""
    if spec.kind != "charuco":
        raise ConfigError(f"{spec.describe()} is not a ChArUco target")
    return cv2.aruco.CharucoBoard((spec.cols, spec.rows), spec.pitch_m, spec.marker_m,
                                  aruco_dictionary(spec.dictionary))
