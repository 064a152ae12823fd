"""Seed 001 §4.3: which detections are close (eq 4.21), the patch between two of them, and the
occlusion CNN's classes for that patch (eq 4.22, :data:`OCCLUSION_LABELS`).

Boxes are ``(x, y, w, h)`` pixels with the meaning and pixel-centre convention of
:mod:`binpick.perception.pose_labels` (``cv2.Rect``-like; centre ``(x - 0.5 + w/2, y - 0.5 + h/2)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from binpick.errors import ImageError
from binpick.perception.pose_labels import as_box, box_center_px

__all__ = ["OCCLUSION_LABELS", "close_pairs", "pair_patch"]

OCCLUSION_LABELS = ("left", "right", "same")
"""Occlusion classes (eq 4.22): the object on the left / the right lies on top, or neither."""


def close_pairs(boxes: np.ndarray | Sequence[Sequence[float]], factor: float = 1.4) -> list[tuple[int, int]]:
    """Pairs of close detections, eq 4.21: ``d(a, b) < factor · (w(a) + w(b)) / 2``.

    Args:
        boxes: ``(N, 4)`` detection boxes ``(x, y, w, h)``, pixels.
        factor: the thesis's 1.4; the comparison is strict.

    Returns:
        ``(i, j)`` index pairs with ``i < j`` in increasing order; ``d`` is the
        distance between the box centres and ``w`` the box width, both pixels.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not factor > 0:
        raise ValueError(f"factor must be positive, got {factor}")
    centres = np.array([box_center_px(row) for row in b]).reshape(-1, 2)
    i, j = np.triu_indices(len(b), k=1)
    d = np.hypot(*(centres[i] - centres[j]).T)
    close = d < factor * (b[i, 2] + b[j, 2]) / 2.0
    return [(int(a), int(c)) for a, c in zip(i[close], j[close])]


def pair_patch(image: np.ndarray, box_a: Sequence[float] | np.ndarray, box_b: Sequence[float] | np.ndarray,
               size: int = 32, side_px: float | None = None) -> np.ndarray:
    """The occlusion CNN's input: the square between two detections, turned so that A is on the left.

    The crop is a square of side ``side_px`` (default: the mean box width
    ``(w_a + w_b) / 2``) centred on the midpoint of the two box centres. Its
    +u axis (patch right) is the direction from A's centre to B's centre and
    its +v axis (patch down) is that direction turned by +90° in the image
    (clockwise as displayed), so the patch is the image rotated, never
    mirrored: A's centre lies on the patch's horizontal midline, left of the
    centre, B's on the right. Sampled bilinearly (border pixels replicated)
    and, when the crop is larger than ``size``, area-averaged down.

    Args:
        image: ``(H, W)`` or ``(H, W, C)`` image the boxes were detected in.
        box_a, box_b: ``(x, y, w, h)`` boxes, pixels; their centres must differ.
        size: output side in pixels (thesis: 32).
        side_px: crop side in image pixels; None = mean box width.

    Returns:
        ``(size, size[, C])`` patch, the dtype of ``image``.
    """
    if image.ndim not in (2, 3) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ImageError(f"image must be (H, W) or (H, W, C), got {image.shape}")
    if int(size) != size or size < 1:
        raise ValueError(f"size must be a positive integer number of pixels, got {size!r}")
    ca, cb = box_center_px(box_a), box_center_px(box_b)
    side = 0.5 * (as_box(box_a)[2] + as_box(box_b)[2]) if side_px is None else float(side_px)
    if not side > 0:
        raise ValueError(f"side_px must be positive, got {side_px}")
    dist = float(np.hypot(*(cb - ca)))
    if dist < 1e-9:
        raise ValueError(f"box_a and box_b have the same centre {ca.tolist()}: the A→B direction is undefined")
    e_u = (cb - ca) / dist
    e_v = np.array([-e_u[1], e_u[0]])
    n = max(int(size), math.ceil(side))
    scale = side / n  # image pixels per sampled pixel
    E = scale * np.column_stack([e_u, e_v])
    M = np.column_stack([E, 0.5 * (ca + cb) - E @ np.full(2, (n - 1) / 2.0)])  # sampled pixel → image pixel
    out = cv2.warpAffine(image, M, (n, n), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_REPLICATE)
    if n != size:
        out = cv2.resize(out, (int(size), int(size)), interpolation=cv2.INTER_AREA)
    return out.reshape((int(size), int(size)) + image.shape[2:])
