"""Cornell grasp dataset: grasp rectangles, the rectangle metric, and the label reader (seed 003, §IV-B).

Seed 003 validates its pose estimation on the Cornell grasping dataset (§IV-B).
The dataset's labels are grasp rectangles, and the standard way to score a
predicted rectangle against them (Jiang et al. 2011; Lenz et al. 2015) is the
*rectangle metric*: the prediction is correct when **any** ground-truth
rectangle has an angle difference below 30° (modulo 180°) **and** a Jaccard
index (IoU) above 25 % with it (:func:`rectangle_match`). (The paper's own
Table 3 uses a different criterion, 30 mm / 20° errors, which needs metric
truth positions.)

File format and conventions
---------------------------
``pcdXXXXcpos.txt`` (positive) and ``pcdXXXXcneg.txt`` (negative) hold 4 lines
per rectangle, each ``"x y"``: a corner in image pixels (``x`` = column ``u``,
``y`` = row ``v``, 640 x 480 images). The dataset's readme: "The first two
coordinates of a rectangle define the line representing the orientation of the
gripper plate. Vertices are listed in counter-clockwise order" (as displayed,
``v`` down). So here corners 1–2 are one jaw (gripper plate) edge, 3–4 the
other, and 2–3, 4–1 run along the jaw-closing direction.

A :class:`GraspRectangle` is ``(center_px, angle_rad, width_px, height_px)``:
``width_px`` is the jaw opening (along the closing direction, edge 2–3),
``height_px`` the plate length (edge 1–2), and ``angle_rad`` the closing
direction in ``[0, π)``, from ``+u`` towards ``+v`` as in
:mod:`binpick.perception.grasp_angles`.

Some popular loaders (GG-CNN's ``grasp.py``) instead read edge 1–2 as the
closing direction; their angles differ from these by 90° and their width and
height are swapped. The rectangle metric is the same either way as long as
predictions and truths are built with one convention, because the IoU does not
depend on it and the 90° offset cancels in the angle difference.

The real dataset has rectangles with ``NaN`` coordinates (e.g. ``pcd0132cpos.txt``);
the reader skips and counts them.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError, DatasetError
from binpick.perception.grasp_angles import angle_difference_rad, wrap_grasp_angle_rad

__all__ = [
    "CornellRectangles",
    "CornellScore",
    "GraspRectangle",
    "read_cornell_file",
    "read_cornell_rectangles",
    "rectangle_iou",
    "rectangle_match",
    "score_cornell_folder",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GraspRectangle:
    """An oriented grasp rectangle in image pixels.

    Attributes:
        center_px: ``(u, v)`` centre, pixels (stored as a tuple of floats).
        angle_rad: jaw-closing direction from ``+u`` towards ``+v``, radians;
            wrapped into ``[0, π)`` on construction.
        width_px: extent along the closing direction (the jaw opening), pixels, > 0.
        height_px: extent along the jaws (the plate length), pixels, > 0.
    """

    center_px: tuple[float, float]
    angle_rad: float
    width_px: float
    height_px: float

    def __post_init__(self) -> None:
        c = np.asarray(self.center_px, dtype=np.float64)
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise ConfigError(f"center_px must be a finite (u, v) pixel, got {self.center_px!r}")
        object.__setattr__(self, "center_px", (float(c[0]), float(c[1])))
        a = float(self.angle_rad)
        if not math.isfinite(a):
            raise ConfigError(f"angle_rad must be finite, got {self.angle_rad!r}")
        object.__setattr__(self, "angle_rad", float(wrap_grasp_angle_rad(a)))
        for name in ("width_px", "height_px"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a finite length > 0 pixels, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)

    @property
    def area_px2(self) -> float:
        """Area in square pixels."""
        return self.width_px * self.height_px

    def corners(self) -> np.ndarray:
        """``(4, 2)`` float64 ``(u, v)`` corners in the Cornell order.

        Corners 1–2 form one jaw edge and 3–4 the other, counter-clockwise as
        displayed (``v`` down); for ``angle_rad = 0`` they are top-left,
        bottom-left, bottom-right, top-right.
        """
        d = np.array([math.cos(self.angle_rad), math.sin(self.angle_rad)]) * (self.width_px / 2)
        e = np.array([-math.sin(self.angle_rad), math.cos(self.angle_rad)]) * (self.height_px / 2)
        c = np.array(self.center_px)
        return np.array([c - d - e, c - d + e, c + d + e, c + d - e])

    @classmethod
    def from_corners(cls, corners: ArrayLike) -> GraspRectangle:
        """The rectangle of 4 corners in the Cornell order (corners 1–2 = a jaw edge), either orientation.

        Hand-labelled corners are not exact rectangles: the centre is the corners'
        mean, the closing direction and width the mean of edges 1→4 and 2→3, the
        plate length the mean of edges 1→2 and 4→3.

        Args:
            corners: ``(4, 2)`` finite ``(u, v)`` pixels.
        """
        p = np.asarray(corners, dtype=np.float64)
        if p.shape != (4, 2) or not np.all(np.isfinite(p)):
            raise ConfigError(f"corners must be a finite (4, 2) array of (u, v) pixels, got shape {p.shape}")
        closing = ((p[3] - p[0]) + (p[2] - p[1])) / 2
        along = ((p[1] - p[0]) + (p[2] - p[3])) / 2
        width, height = float(np.hypot(*closing)), float(np.hypot(*along))
        if width <= 1e-9 or height <= 1e-9:
            raise ConfigError(f"corners {p.tolist()} span no area (width {width:.3g} px, height {height:.3g} px)")
        return cls(tuple(p.mean(axis=0)), math.atan2(closing[1], closing[0]), width, height)


def rectangle_iou(a: GraspRectangle, b: GraspRectangle) -> float:
    """Jaccard index (intersection over union) of two rectangles' areas, in ``[0, 1]``.

    The intersection is the exact polygon (``cv2.intersectConvexConvex``),
    computed in float32 about ``a``'s centre.
    """
    origin = np.array(a.center_px)
    pa = (a.corners() - origin).astype(np.float32)
    pb = (b.corners() - origin).astype(np.float32)
    inter, _ = cv2.intersectConvexConvex(pa, pb)
    inter = min(max(float(inter), 0.0), a.area_px2, b.area_px2)
    return inter / (a.area_px2 + b.area_px2 - inter)


def rectangle_match(
    pred: GraspRectangle,
    truth: Iterable[GraspRectangle],
    iou_min: float = 0.25,
    angle_max_rad: float = math.radians(30.0),
) -> bool:
    """The rectangle metric: does ``pred`` match **any** truth rectangle?

    A match needs an angle difference (modulo 180°) ``< angle_max_rad`` **and**
    an IoU ``> iou_min``. No truth rectangles: False.

    Args:
        pred: the predicted rectangle.
        truth: the image's ground-truth (positive) rectangles.
        iou_min: IoU to exceed, in ``[0, 1)``; 0.25 is the standard.
        angle_max_rad: angle difference to stay below, in ``(0, π/2]``; 30° is the standard.
    """
    if not 0.0 <= iou_min < 1.0:
        raise ConfigError(f"iou_min must be in [0, 1), got {iou_min}")
    if not 0.0 < angle_max_rad <= math.pi / 2:
        raise ConfigError(f"angle_max_rad must be in (0, π/2] radians, got {angle_max_rad}")
    for t in truth:
        if angle_difference_rad(pred.angle_rad, t.angle_rad) < angle_max_rad and rectangle_iou(pred, t) > iou_min:
            return True
    return False


@dataclass(frozen=True)
class CornellRectangles:
    """The rectangles of one Cornell label file.

    Attributes:
        path: the file read.
        rectangles: the valid rectangles, in file order.
        skipped_lines: first line number (1-based) of each rectangle skipped
            because it has NaN coordinates.
    """

    path: Path
    rectangles: tuple[GraspRectangle, ...]
    skipped_lines: tuple[int, ...]

    @property
    def n_skipped(self) -> int:
        """Number of rectangles skipped for NaN coordinates."""
        return len(self.skipped_lines)


def read_cornell_file(path: str | Path) -> CornellRectangles:
    """Read a ``pcdXXXXcpos.txt`` / ``pcdXXXXcneg.txt`` label file.

    Four non-blank lines ``"x y"`` per rectangle (blank lines are ignored).
    A rectangle with a NaN coordinate is skipped and recorded; any other
    unparsable or non-finite value, or a number of points that is not a multiple
    of 4, raises :class:`~binpick.errors.DatasetError` naming the file and line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise DatasetError(f"cannot read Cornell label file {p}: {e}") from e
    points: list[tuple[float, float]] = []
    line_nos: list[int] = []
    for no, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        try:
            if len(fields) != 2:
                raise ValueError(f"{len(fields)} fields")
            x, y = float(fields[0]), float(fields[1])
        except ValueError as e:
            raise DatasetError(f"{p}:{no}: expected two numbers 'x y' (a rectangle corner in pixels), "
                               f"got {line.strip()!r} ({e})") from None
        if math.isinf(x) or math.isinf(y):
            raise DatasetError(f"{p}:{no}: infinite coordinate {line.strip()!r}; only NaN marks a missing corner")
        points.append((x, y))
        line_nos.append(no)
    if len(points) % 4:
        raise DatasetError(f"{p}: {len(points)} corner lines, not a multiple of 4 (4 per rectangle); the last "
                           f"rectangle, from line {line_nos[len(points) // 4 * 4]}, is incomplete")
    rects: list[GraspRectangle] = []
    skipped: list[int] = []
    for i in range(0, len(points), 4):
        quad = np.array(points[i:i + 4])
        if np.isnan(quad).any():
            skipped.append(line_nos[i])
            continue
        try:
            rects.append(GraspRectangle.from_corners(quad))
        except ConfigError as e:
            raise DatasetError(f"{p}:{line_nos[i]}: degenerate rectangle: {e}") from None
    return CornellRectangles(p, tuple(rects), tuple(skipped))


def read_cornell_rectangles(path: str | Path) -> list[GraspRectangle]:
    """The valid rectangles of a Cornell label file (:func:`read_cornell_file`); logs how many were skipped."""
    f = read_cornell_file(path)
    if f.n_skipped:
        log.info("%s: skipped %d rectangle(s) with NaN corners (from lines %s)", f.path, f.n_skipped,
                 ", ".join(map(str, f.skipped_lines)))
    return list(f.rectangles)


@dataclass(frozen=True)
class CornellScore:
    """The rectangle metric over a Cornell folder: ``correct`` of ``images`` scored, ``skipped`` unreadable
    images or files without a valid positive rectangle."""

    images: int
    correct: int
    skipped: int

    @property
    def accuracy(self) -> float | None:
        return self.correct / self.images if self.images else None


def score_cornell_folder(folder: str | Path, choose: Callable[[np.ndarray], tuple[np.ndarray, float]],
                         limit: int | None = None) -> CornellScore:
    """Score a grasp predictor on the Cornell dataset's ``pcdNNNNr.png`` + ``pcdNNNNcpos.txt`` pairs.

    The predictor gives a grasp centre and angle only (seed 003's network); its rectangle takes the
    median width and height of the image's positive rectangles, the usual way to score position and
    angle alone. An image counts as correct when :func:`rectangle_match` holds for any positive.

    Args:
        folder: searched recursively.
        choose: ``rgb (H, W, 3) uint8 → (centre (2,) px, angle rad)``, e.g. ``choose_grasp`` on the image.
        limit: score at most this many images (sorted by name).
    """
    pairs = sorted(Path(folder).rglob("pcd*cpos.txt"))[:limit]
    correct = skipped = scored = 0
    for cpos in pairs:
        image = cv2.imread(str(cpos.with_name(cpos.name.replace("cpos.txt", "r.png"))), cv2.IMREAD_COLOR)
        try:
            truths = read_cornell_rectangles(cpos)
        except DatasetError as e:
            log.warning("skipping %s: %s", cpos, e)
            truths = []
        if image is None or not truths:
            skipped += 1
            continue
        centre, angle = choose(np.ascontiguousarray(image[..., ::-1]))
        size = np.median([[t.width_px, t.height_px] for t in truths], axis=0)
        pred = GraspRectangle(tuple(np.asarray(centre, float)), float(angle), float(size[0]), float(size[1]))
        scored += 1
        correct += int(rectangle_match(pred, truths))
    return CornellScore(scored, correct, skipped)
