"""COCO box and mask AP of an instance-segmentation model on a held-out bin-capture folder (seed 003 Table 1).

The folder is read by :func:`binpick.training.instance_captures.load_instance_captures`;
the model's detections (every score, as COCO's AP needs) are scored by
:func:`binpick.perception.mask_ap.coco_ap`. The same images also time the run-time call (the
recipes' score threshold, 2 torch threads), the figure seed 003's speed bar is about.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from binpick.perception.mask_ap import MIN_PIXELS, coco_ap, predict_instances
from binpick.training.instance_captures import load_instance_captures

if TYPE_CHECKING:
    from torch import nn

__all__ = ["evaluate_mask_ap", "run_time_ms"]


def run_time_ms(model: nn.Module, images: Sequence[np.ndarray], threads: int = 2, score_threshold: float = 0.5) -> float | None:
    """Median wall ms of :func:`predict_instances` at the run-time ``score_threshold`` over ``images``
    (one untimed call first), with ``threads`` torch threads; None without images."""
    import torch

    if len(images) == 0:
        return None
    prev = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        predict_instances(model, images[0], score_threshold=score_threshold)
        ms = []
        for im in images:
            t0 = time.perf_counter()
            predict_instances(model, im, score_threshold=score_threshold)
            ms.append((time.perf_counter() - t0) * 1e3)
    finally:
        torch.set_num_threads(prev)
    return statistics.median(ms)


def evaluate_mask_ap(model: nn.Module, data_dir: Path, size: tuple[int, int] | None = None,
                     min_pixels: int = MIN_PIXELS, max_samples: int | None = None) -> dict[str, Any]:
    """COCO AP of ``model`` on the capture folder ``data_dir``, at ``size = (w, h)`` pixels.

    ``size`` defaults to the model's working size ``(max_size, min_size)`` (320×256 for the
    default ``mask_rcnn``). Returns :func:`~binpick.perception.mask_ap.coco_ap`'s numbers plus
    ``n_images``, ``n_instances``, ``size`` and ``instances_ms_2threads`` (:func:`run_time_ms`).
    """
    if size is None:
        size = (int(model.config["max_size"]), int(model.config["min_size"]))
    images, targets, manifest = load_instance_captures(data_dir, size, min_pixels, max_samples)
    predictions = [predict_instances(model, im, score_threshold=0.0) for im in images]
    n_classes = int(manifest.get("n_object_classes", 0)) or None
    return {**coco_ap(targets, predictions, n_classes), "n_images": len(images),
            "n_instances": int(sum(len(t) for t in targets)), "size": [int(size[0]), int(size[1])],
            "instances_ms_2threads": run_time_ms(model, images)}
