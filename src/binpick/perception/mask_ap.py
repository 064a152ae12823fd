"""COCO-style box and mask AP of an instance-segmentation model's predictions (seed 003 Table 1).

The paper reports COCO's AP@[.5:.95], AP50 and AP75 for boxes and masks; this
computes the same numbers with pycocotools' ``COCOeval``. The ground truth comes
from instance-id images (as bin captures store them): one instance per part id
with at least ``min_pixels`` visible pixels, its class from the capture's
part id → class map.

* :func:`instances_from_ids`: an instance-id image → :class:`InstanceTargets`
  (the training targets too);
* :func:`predict_instances`: a model and an RGB image → :class:`Instance` list;
* :func:`coco_ap`: targets and predictions → the six AP numbers (:class:`MaskApAccumulator`
  the same, one image at a time).

A capture folder is read and scored by :mod:`binpick.training.instance_captures`
and :mod:`binpick.training.mask_ap_evaluation`.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from binpick.errors import ImageError

if TYPE_CHECKING:
    from torch import nn

__all__ = ["AP_KEYS", "MIN_PIXELS", "Instance", "InstanceTargets", "MaskApAccumulator", "coco_ap",
           "instances_from_ids", "predict_instances"]

AP_KEYS = ("bbox_ap", "bbox_ap50", "bbox_ap75", "segm_ap", "segm_ap50", "segm_ap75")
MIN_PIXELS = 16  # visible pixels an instance needs to count (at the working resolution)


@dataclass(frozen=True, eq=False)
class InstanceTargets:
    """The ground-truth instances of one image.

    Attributes:
        masks: ``(N, H, W)`` bool.
        boxes: ``(N, 4)`` float32 ``x1, y1, x2, y2`` in pixel-edge coordinates (a mask covering
            columns 3..5 has ``x1 = 3, x2 = 6``), as torchvision's detection models use them.
        labels: ``(N,)`` int64 object classes, 1..K (0 is the background).
    """

    masks: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray

    def __len__(self) -> int:
        return len(self.labels)


class Instance(NamedTuple):
    """One predicted instance: ``mask`` ``(H, W)`` bool, ``box`` ``(4,)`` float32 x1 y1 x2 y2, ``score``
    in [0, 1] and ``class_id`` 1..K."""

    mask: np.ndarray
    box: np.ndarray
    score: float
    class_id: int


def _boxes_of(masks: np.ndarray) -> np.ndarray:
    boxes = np.zeros((len(masks), 4), np.float32)
    for k, m in enumerate(masks):
        ys, xs = np.nonzero(m)
        boxes[k] = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    return boxes


def instances_from_ids(ids: np.ndarray, instance_class: dict[int, int],
                       min_pixels: int = MIN_PIXELS) -> InstanceTargets:
    """Ground truth of an instance-id image: a mask, box and class per id with ``>= min_pixels`` pixels.

    Args:
        ids: ``(H, W)`` integer part ids, 0 = none.
        instance_class: part id → object class (1..K); ids missing here are not instances.
        min_pixels: fewer visible pixels than this (a sliver behind another part) are skipped.
    """
    if ids.ndim != 2 or not np.issubdtype(ids.dtype, np.integer):
        raise ImageError(f"expected an (H, W) integer instance-id image, got {ids.dtype} {ids.shape}")
    found, counts = np.unique(ids, return_counts=True)
    keep = [int(i) for i, n in zip(found, counts) if i != 0 and n >= min_pixels and int(i) in instance_class]
    masks = ids[None] == np.asarray(keep, ids.dtype).reshape(-1, 1, 1)
    labels = np.asarray([instance_class[i] for i in keep], np.int64)
    return InstanceTargets(masks, _boxes_of(masks), labels)


def predict_instances(model: nn.Module, rgb: np.ndarray, score_threshold: float = 0.5,
                      mask_threshold: float = 0.5) -> list[Instance]:
    """The instances ``model`` (a torchvision-style detector, e.g. ``mask_rcnn``) finds in one image.

    Args:
        rgb: ``(H, W, 3)`` uint8; the model resizes it itself and returns masks at ``(H, W)``.
        score_threshold: instances scoring below it are dropped (0 keeps all, for AP).
        mask_threshold: a pixel belongs to the mask where its probability is above it.

    Returns:
        Instances by decreasing score. The model's train/eval mode is restored afterwards.
    """
    import torch

    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ImageError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.dtype} {rgb.shape}")
    x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float().div_(255.0)
    was_training = model.training
    heads = getattr(model, "roi_heads", None)
    box_threshold = getattr(heads, "score_thresh", None)
    model.eval()
    try:
        if box_threshold is not None and score_threshold > box_threshold:
            # the detector drops boxes scoring at or below its own threshold before NMS and the mask
            # head; raised to just under ours it returns exactly the instances kept below (a box is
            # only suppressed by a better one), and skips the mask head's work on the others
            heads.score_thresh = float(np.nextafter(score_threshold, -np.inf))
        with torch.inference_mode():
            out = model([x])[0]
    finally:
        model.train(was_training)
        if box_threshold is not None:
            heads.score_thresh = box_threshold
    keep = (out["scores"] >= score_threshold).nonzero().flatten()
    masks = (out["masks"][keep, 0] > mask_threshold).numpy()
    boxes, scores, labels = out["boxes"][keep].numpy(), out["scores"][keep].tolist(), out["labels"][keep].tolist()
    return [Instance(masks[k], boxes[k].astype(np.float32), float(scores[k]), int(labels[k]))
            for k in range(len(scores))]


def _rle(masks: np.ndarray) -> list[dict[str, Any]]:
    from pycocotools import mask as mask_util

    if len(masks) == 0:
        return []
    return mask_util.encode(np.asfortranarray(np.moveaxis(masks, 0, -1).astype(np.uint8)))


def _xywh(box: np.ndarray) -> list[float]:
    x1, y1, x2, y2 = (float(v) for v in box)
    return [x1, y1, x2 - x1, y2 - y1]


class MaskApAccumulator:
    """COCO AP over images added one at a time (:meth:`add`, then :meth:`result`).

    Each image's masks are run-length encoded as it comes, so the full-size masks of a large set of
    big photos never sit in memory together.
    """

    def __init__(self) -> None:
        self._images: list[dict[str, Any]] = []
        self._annotations: list[dict[str, Any]] = []
        self._dets: dict[str, list[dict[str, Any]]] = {"bbox": [], "segm": []}
        self._max_class = 0

    def __len__(self) -> int:
        return len(self._images)

    def add(self, targets: InstanceTargets, predictions: Sequence[Instance]) -> None:
        """One image: its ground truth and the predicted instances (any order, every score)."""
        image_id = len(self._images) + 1
        h, w = targets.masks.shape[1:]
        self._images.append({"id": image_id, "height": int(h), "width": int(w)})
        for box, label, rle, area in zip(targets.boxes, targets.labels, _rle(targets.masks),
                                         targets.masks.sum((1, 2))):
            self._annotations.append({"id": len(self._annotations) + 1, "image_id": image_id,
                                      "category_id": int(label), "bbox": _xywh(box), "area": float(area),
                                      "iscrowd": 0, "segmentation": rle})
            self._max_class = max(self._max_class, int(label))
        rles = _rle(np.stack([p.mask for p in predictions])) if predictions else []
        for k, p in enumerate(predictions):
            d = {"image_id": image_id, "category_id": int(p.class_id), "score": float(p.score)}
            # one geometry per evaluation: loadRes takes a det's area from its bbox when it has one
            self._dets["segm"].append({**d, "segmentation": rles[k]})
            self._dets["bbox"].append({**d, "bbox": _xywh(p.box)})
            self._max_class = max(self._max_class, int(p.class_id))

    def result(self, n_classes: int | None = None) -> dict[str, float]:
        """The six numbers of :func:`coco_ap` over the images added so far."""
        gt = self._ground_truth(n_classes or max(self._max_class, 1))
        out = {}
        for iou_type in ("bbox", "segm"):
            ap, ap50, ap75 = _evaluate(gt, self._dets[iou_type], iou_type)
            out.update({f"{iou_type}_ap": ap, f"{iou_type}_ap50": ap50, f"{iou_type}_ap75": ap75})
        return out

    def _ground_truth(self, n_classes: int):
        from pycocotools.coco import COCO

        gt = COCO()
        gt.dataset = {"images": self._images, "annotations": self._annotations,
                      "categories": [{"id": k, "name": str(k)} for k in range(1, n_classes + 1)]}
        with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints progress
            gt.createIndex()
        return gt


def _evaluate(gt, dets: list[dict[str, Any]], iou_type: str) -> tuple[float, float, float]:
    from pycocotools.cocoeval import COCOeval

    if not dets:
        return 0.0, 0.0, 0.0
    with contextlib.redirect_stdout(io.StringIO()):
        e = COCOeval(gt, gt.loadRes(dets), iou_type)
        e.evaluate()
        e.accumulate()
        e.summarize()
    return tuple(float(s) if s >= 0 else float("nan") for s in e.stats[:3])  # -1: no ground truth


def coco_ap(targets: Sequence[InstanceTargets], predictions: Sequence[Sequence[Instance]],
            n_classes: int | None = None) -> dict[str, float]:
    """COCO box and mask AP of ``predictions`` (per image, any order) against ``targets``.

    Args:
        n_classes: object classes K (ids 1..K); default: the largest id seen.

    Returns:
        ``bbox_ap`` (AP@[.5:.95]), ``bbox_ap50``, ``bbox_ap75``, ``segm_ap``, ``segm_ap50``,
        ``segm_ap75``, in [0, 1]; 0 when nothing was predicted, NaN when there is no ground truth.
    """
    if len(targets) != len(predictions):
        raise ValueError(f"{len(targets)} images of ground truth but predictions for {len(predictions)}")
    acc = MaskApAccumulator()
    for t, p in zip(targets, predictions):
        acc.add(t, p)
    return acc.result(n_classes)
