"""A bin-capture folder (``binpick bins capture`` or ``binpick bins import``) as images and instance targets.

Besides the dataset layout of :mod:`binpick.training.data`, each label line
names an instance-id image (``instances``: uint16 part ids, 0 = none) and maps
part ids to object classes 1..K (``instance_class``); the targets follow
:func:`binpick.perception.mask_ap.instances_from_ids`. Mask R-CNN trains
(:mod:`binpick.training.mask_rcnn_training`) and is scored
(:mod:`binpick.training.mask_ap_evaluation`) on them.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from binpick.errors import DatasetError
from binpick.models.predictor import resize_mask
from binpick.perception.mask_ap import MIN_PIXELS, InstanceTargets, instances_from_ids
from binpick.training.data import load_images, read_index

__all__ = ["load_instance_captures"]


def load_instance_captures(data_dir: Path, size: tuple[int, int], min_pixels: int = MIN_PIXELS,
                           max_samples: int | None = None) -> tuple[np.ndarray, list[InstanceTargets], dict]:
    """Images and ground truth of a bin-capture folder at ``size = (w, h)`` pixels.

    Images are resized with INTER_AREA (as the predictor does), instance ids with nearest
    neighbour; ``min_pixels`` applies at ``size``.

    Returns:
        ``(images (N, h, w, 3) uint8 RGB, targets, manifest)``.

    Raises:
        DatasetError: not a complete capture folder, or one without instance images.
    """
    index = read_index(data_dir, max_samples)
    if "instances" not in index.labels[0] or "instance_class" not in index.labels[0]:
        raise DatasetError(f"{data_dir} has no instance images: capture labelled bins into it first",
                           step="capture_bins", inputs={"out": data_dir})
    targets = []
    for label in index.labels:
        ids = cv2.imread(str(index.root / label["instances"]), cv2.IMREAD_UNCHANGED)
        if ids is None:
            raise DatasetError(f"cannot read {index.root / label['instances']}: capture the bins again")
        classes = {int(k): int(v) for k, v in label["instance_class"].items()}
        targets.append(instances_from_ids(resize_mask(ids, size), classes, min_pixels))
    return load_images(index, size), targets, index.manifest
