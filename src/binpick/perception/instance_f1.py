"""Instance-level F1 (paper 5.2, eq (1)): one-to-one IoU matching of predicted and
ground-truth instance label maps, ``F1 = 2 TP / (2 TP + FP + FN)`` per image, averaged
over images.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from binpick.errors import ConfigError, ImageError

__all__ = ["f1_score", "match_instances", "mean_f1"]


def _overlaps(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Non-zero ids of both maps, their areas, and the ``(P, G)`` intersection counts."""
    p_ids, p_idx = np.unique(pred, return_inverse=True)
    g_ids, g_idx = np.unique(gt, return_inverse=True)
    joint = np.bincount(p_idx.ravel() * len(g_ids) + g_idx.ravel(), minlength=len(p_ids) * len(g_ids))
    inter = joint.reshape(len(p_ids), len(g_ids))
    p_area, g_area = inter.sum(1), inter.sum(0)
    pk, gk = p_ids != 0, g_ids != 0
    return p_ids[pk], g_ids[gk], p_area[pk], g_area[gk], inter[np.ix_(pk, gk)]


def match_instances(
    pred_labels: np.ndarray, gt_labels: np.ndarray, iou_min: float = 0.5, gt_ignore: set[int] | None = None
) -> tuple[int, int, int]:
    """True positives, false positives and false negatives of one image.

    Predictions and non-ignored GT instances are matched one-to-one (Hungarian,
    :func:`scipy.optimize.linear_sum_assignment`) among pairs with IoU >= ``iou_min``,
    maximising the number of matches, then their total IoU. An unmatched prediction
    that has IoU >= ``iou_min`` with an ignored GT instance, or lies mostly (over half
    of its pixels) inside one, counts neither as TP nor as FP. Ignored GT instances
    never count as FN.

    Args:
        pred_labels: ``(H, W)`` integer predicted instance ids, 0 = none.
        gt_labels: ``(H, W)`` integer ground-truth instance ids, 0 = none.
        iou_min: IoU needed for a match, in (0, 1].
        gt_ignore: GT ids to ignore (crowd regions, parts cut by the image edge...).

    Returns:
        ``(TP, FP, FN)``.
    """
    pred, gt = np.asarray(pred_labels), np.asarray(gt_labels)
    if pred.shape != gt.shape or pred.ndim != 2 or not all(np.issubdtype(a.dtype, np.integer) for a in (pred, gt)):
        raise ImageError(f"pred_labels and gt_labels must be (H, W) integer label maps of one size, "
                         f"got {pred.dtype} {pred.shape} and {gt.dtype} {gt.shape}")
    if not 0.0 < iou_min <= 1.0:
        raise ConfigError(f"iou_min must be in (0, 1], got {iou_min}")
    p_ids, g_ids, p_area, g_area, inter = _overlaps(pred, gt)
    iou = inter / np.maximum(p_area[:, None] + g_area[None, :] - inter, 1)
    ignored = np.isin(g_ids, list(gt_ignore or ()))
    kept = iou[:, ~ignored]
    valid = kept >= iou_min - 1e-12
    weight = np.where(valid, min(kept.shape) + 1 + kept, 0.0)  # one more match beats any IoU gain
    rows, cols = linear_sum_assignment(weight, maximize=True)
    hit = valid[rows, cols]
    tp = int(hit.sum())
    matched = np.zeros(len(p_ids), bool)
    matched[rows[hit]] = True
    to_ignored = ((iou[:, ignored] >= iou_min - 1e-12) | (inter[:, ignored] * 2 > p_area[:, None])).any(1)
    fp = int((~matched & ~to_ignored).sum())
    fn = int((~ignored).sum()) - tp
    return tp, fp, fn


def f1_score(tp: int, fp: int, fn: int) -> float:
    """Eq (1): ``2 TP / (2 TP + FP + FN)``; 1.0 when all three are 0 (nothing to find, nothing found)."""
    if min(tp, fp, fn) < 0:
        raise ConfigError(f"TP, FP and FN must be counts >= 0, got {tp}, {fp}, {fn}")
    den = 2 * tp + fp + fn
    return 1.0 if den == 0 else 2.0 * tp / den


def mean_f1(counts: Iterable[Sequence[int]]) -> float:
    """Mean over images of :func:`f1_score`; ``counts`` = one ``(TP, FP, FN)`` per image."""
    scores = [f1_score(*c) for c in counts]
    if not scores:
        raise ConfigError("mean_f1 needs the (TP, FP, FN) of at least one image")
    return float(np.mean(scores))
