"""Surface / border class masks (paper 3.2): each part class gets a *surface* label and
a *border* label, the border being a thin band along the part's own outline.

The borders teach the network where one part ends and its neighbour begins, so the
post-processing (distance transform + watershed) can split touching parts.

Label layout for ``n`` object classes: ``0`` background, ``k`` surface of class ``k``,
``n + k`` border of class ``k`` (``k = 1..n``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import numpy as np

from binpick.errors import ConfigError

__all__ = ["class_names", "surface_border_mask"]

_MAX_CLASSES = 127  # 2 n + 1 labels must fit in uint8


def _check_inputs(instances: np.ndarray, instance_class: Mapping[int, int], n_classes: int, border_px: int) -> None:
    if instances.ndim != 2 or not np.issubdtype(instances.dtype, np.integer):
        raise ConfigError(f"instances must be an (H, W) integer id map, got {instances.dtype} {instances.shape}")
    if isinstance(n_classes, bool) or not isinstance(n_classes, (int, np.integer)) \
            or not 1 <= n_classes <= _MAX_CLASSES:
        raise ConfigError(f"n_classes must be an integer in 1..{_MAX_CLASSES} (labels are uint8), got {n_classes!r}")
    if isinstance(border_px, bool) or not isinstance(border_px, (int, np.integer)) or border_px < 0:
        raise ConfigError(f"border_px must be an integer >= 0 (0 = no border), got {border_px!r}")
    for inst, k in instance_class.items():
        if int(inst) == 0:
            raise ConfigError("instance_class maps id 0, but 0 means 'no instance': remove that entry")
        if not 1 <= int(k) <= n_classes:
            raise ConfigError(f"instance {inst} has class {k}, outside 1..{n_classes}: fix instance_class or n_classes")


def _border_band(own: np.ndarray, border_px: int) -> np.ndarray:
    """Pixels of ``own`` (bool, padded crop) within ``border_px`` (Euclidean) of a non-own pixel."""
    dist = cv2.distanceTransform(own.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return own & (dist <= border_px)


def surface_border_mask(
    instances: np.ndarray, instance_class: Mapping[int, int], n_classes: int, border_px: int
) -> np.ndarray:
    """Class mask with surface and border labels from an instance id map.

    The border of an instance is the band of its own pixels within ``border_px``
    pixels (Euclidean, pixel centres) of a pixel that is not the same instance:
    background, clutter or another part, so two touching parts both get a band on
    their shared edge. The image edge is not an outline (the part continues beyond
    it), so a part cut by the edge has no band there.

    Args:
        instances: ``(H, W)`` integer instance ids, 0 = none.
        instance_class: instance id -> object class ``k`` in ``1..n_classes``; ids
            not in it (clutter, distractors) are background.
        n_classes: number of object classes ``n`` (1..127).
        border_px: band width in pixels; 0 = no border labels.

    Returns:
        ``(H, W)`` uint8: 0 background, ``k`` surface, ``n_classes + k`` border of class ``k``.
    """
    instances = np.asarray(instances)
    _check_inputs(instances, instance_class, n_classes, border_px)
    out = np.zeros(instances.shape, np.uint8)
    pad = int(border_px) + 1
    # Replicate padding: beyond the image edge the same instance continues.
    padded = np.pad(instances, pad, mode="edge")
    for inst, k in instance_class.items():
        own = instances == inst
        if not own.any():
            continue
        out[own] = k
        if border_px == 0:
            continue
        rows, cols = np.nonzero(own)
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        crop = padded[r0:r1 + 2 * pad, c0:c1 + 2 * pad] == inst
        band = _border_band(crop, int(border_px))[pad:-pad, pad:-pad]
        out[r0:r1, c0:c1][band] = n_classes + k
    return out


def class_names(object_names: Sequence[str]) -> dict[int, str]:
    """Label -> name for :func:`surface_border_mask` (background, label 0, is not listed).

    Args:
        object_names: the ``n`` object class names, class ``k`` = ``object_names[k - 1]``.

    Returns:
        ``{1: "<name 1> surface", ..., n: "<name n> surface", n + 1: "<name 1> border", ...}``.
    """
    names = list(object_names)
    if not names or any(not isinstance(s, str) or not s.strip() for s in names):
        raise ConfigError(f"object_names must be a non-empty list of non-empty names, got {names!r}")
    if len(set(names)) != len(names):
        raise ConfigError(f"object_names must be unique, got {names!r}")
    if len(names) > _MAX_CLASSES:
        raise ConfigError(f"at most {_MAX_CLASSES} object classes fit a uint8 mask, got {len(names)}")
    n = len(names)
    out = {k + 1: f"{s} surface" for k, s in enumerate(names)}
    out.update({n + k + 1: f"{s} border" for k, s in enumerate(names)})
    return out
