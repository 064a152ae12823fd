"""Detection boxes ``(x, y, w, h)`` in float pixels (``cv2.Rect`` meaning: top-left pixel and size): IoU,
greedy non-maximum suppression, and precision and recall against true boxes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Detections", "DetectionMetrics", "box_iou", "non_max_suppression", "evaluate_detections"]


@dataclass(frozen=True, eq=False)
class Detections:
    """``boxes`` ``(N, 4)`` float64 ``(x, y, w, h)`` px and ``scores`` ``(N,)``, best first."""

    boxes: np.ndarray
    scores: np.ndarray


@dataclass(frozen=True)
class DetectionMetrics:
    """Greedy matching at an IoU threshold: counts, ``precision = tp/(tp+fp)``, ``recall = tp/(tp+fn)``
    (1.0 where the denominator is 0)."""

    true_positives: int
    false_positives: int
    false_negatives: int
    precision: float
    recall: float


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N, M)`` intersection over union of ``(N, 4)`` and ``(M, 4)`` ``(x, y, w, h)`` boxes."""
    a, b = np.asarray(a, np.float64).reshape(-1, 4), np.asarray(b, np.float64).reshape(-1, 4)
    lo = np.maximum(a[:, None, :2], b[None, :, :2])
    hi = np.minimum(a[:, None, :2] + a[:, None, 2:], b[None, :, :2] + b[None, :, 2:])
    inter = np.prod(np.clip(hi - lo, 0.0, None), axis=2)
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def non_max_suppression(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Greedy NMS: indices of the kept boxes, best score first; a box whose IoU with a kept, better
    box exceeds ``iou_threshold`` is dropped (ties in score: the lower index wins)."""
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    order = np.argsort(-np.asarray(scores, np.float64), kind="stable")
    keep: list[int] = []
    while order.size:
        keep.append(int(order[0]))
        rest = order[1:]
        order = rest[box_iou(boxes[order[0]], boxes[rest])[0] <= iou_threshold]
    return np.array(keep, dtype=np.int64)


def evaluate_detections(predictions: Sequence[Detections], ground_truth: Sequence[np.ndarray],
                        iou_threshold: float = 0.5) -> DetectionMetrics:
    """Precision and recall over images: predictions matched greedily, best score first, each to the
    unmatched ground-truth box of highest IoU, a match needing IoU ≥ ``iou_threshold``.

    Args:
        predictions: one :class:`Detections` per image.
        ground_truth: one ``(M, 4)`` array of true boxes per image.
        iou_threshold: 0.5 (PASCAL VOC).
    """
    if len(predictions) != len(ground_truth):
        raise ValueError(f"{len(predictions)} predictions for {len(ground_truth)} ground-truth images")
    tp = fp = fn = 0
    for det, gt in zip(predictions, ground_truth):
        gt = np.asarray(gt, np.float64).reshape(-1, 4)
        iou = box_iou(det.boxes, gt)
        free = np.ones(len(gt), bool)
        for i in np.argsort(-det.scores, kind="stable"):
            cand = np.where(free, iou[i], -1.0) if len(gt) else np.zeros(0)
            if len(cand) and cand.max() >= iou_threshold:
                free[int(np.argmax(cand))] = False
                tp += 1
            else:
                fp += 1
        fn += int(free.sum())
    return DetectionMetrics(tp, fp, fn, tp / (tp + fp) if tp + fp else 1.0, tp / (tp + fn) if tp + fn else 1.0)
