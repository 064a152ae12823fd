"""Training seed 001's HOG detector (§4.1, Dalal & Triggs): a linear SVM on HOG windows with hard-negative
mining, from positive patches, part-free images and cluttered scenes
(:func:`train_detector`; the features and the detection are :mod:`binpick.perception.hog_detector`'s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from binpick.errors import DatasetError
from binpick.perception.boxes import box_iou
from binpick.perception.hog_detector import (
    HogConfig,
    HogDetector,
    hog_descriptor,
    pyramid_levels,
    window_descriptor,
    window_grid,
    window_scores,
)

__all__ = ["HogTraining", "fit_linear_svm", "train_detector"]


@dataclass(frozen=True)
class HogTraining:
    """A trained detector and how it was trained: sample counts and hard negatives added per round."""

    detector: HogDetector
    positives: int
    negatives: int
    hard_negatives_per_round: tuple[int, ...]



def fit_linear_svm(X: np.ndarray, y: np.ndarray, c: float,
                   init: tuple[np.ndarray, float] | None = None) -> tuple[np.ndarray, float]:
    """Linear SVM: the primal L2-regularised squared-hinge problem (scikit-learn ``LinearSVC``'s default
    loss), solved with scipy's L-BFGS-B (deterministic; no extra dependency).

    Minimises ``½‖w‖² + c Σᵢ κᵢ max(0, 1 - yᵢ (w·xᵢ + b))²`` with class-balanced
    ``κᵢ = N / (2 N_{yᵢ})``; the bias is not regularised. The problem is convex
    (strictly in ``w``), so ``init`` changes only the iterations needed.

    Args:
        X: ``(N, D)`` features.
        y: ``(N,)`` labels ±1, both present.
        c: loss weight.
        init: optional ``(w, b)`` start (warm start between hard-negative rounds).

    Returns:
        ``(w (D,) float64, b)``.
    """
    X = np.asarray(X, np.float64)
    y = np.asarray(y, np.float64)
    if set(np.unique(y)) != {-1.0, 1.0}:
        raise DatasetError("the SVM needs both positive (+1) and negative (-1) samples: add the missing kind")
    kappa = np.where(y > 0, len(y) / (2.0 * np.sum(y > 0)), len(y) / (2.0 * np.sum(y < 0)))

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        w, b = theta[:-1], theta[-1]
        m = np.maximum(0.0, 1.0 - y * (X @ w + b))
        g = -2.0 * c * kappa * m * y
        return 0.5 * w @ w + c * np.sum(kappa * m * m), np.concatenate([w + X.T @ g, [g.sum()]])

    x0 = np.zeros(X.shape[1] + 1) if init is None else np.concatenate([init[0], [init[1]]])
    res = minimize(objective, x0, jac=True, method="L-BFGS-B", options={"maxiter": 2000, "gtol": 1e-8})
    return res.x[:-1].copy(), float(res.x[-1])


def train_detector(positives: Sequence[np.ndarray], negative_images: Sequence[np.ndarray],
                   config: HogConfig = HogConfig(),
                   scenes: Sequence[tuple[np.ndarray, np.ndarray]] = ()) -> HogTraining:
    """Train the detector with hard-negative mining (Dalal & Triggs; thesis §4.1).

    1. Positives: one window per patch (resized to the window size); with
       ``rotate_positives`` also turned by 90°, 180°, 270°; with ``flip_positives``
       the mirror image of each.
    2. Negatives: ``random_negatives_per_image`` windows drawn from each
       negative image's pyramid (images that contain no part).
    3. For ``hard_negative_rounds`` rounds: score every pyramid window of every
       negative image and of every scene image (there only windows whose IoU with
       each of its part boxes is below ``scene_negative_iou``), add the (at most
       ``max_hard_negatives_per_round``) best-scoring ones above
       ``hard_negative_score`` not yet in the set, retrain; stop early when there are none.

    Args:
        positives: patches tightly framing a part (any size, square), uint8.
        negative_images: part-free images, each at least one window large, uint8.
        config: geometry and training settings.
        scenes: ``(image, boxes (M, 4) px)`` images with parts in them and the boxes of *every*
            visible part (occluded ones too, so that no window on a part is called negative).

    Returns:
        The detector and the sample counts.
    """
    if not positives or not negative_images:
        raise DatasetError(f"training needs positive patches and negative images, got {len(positives)} and "
                           f"{len(negative_images)}: add the missing kind")
    X_pos = [hog_descriptor(p, config) for p in _positive_variants(positives, config)]
    rng = np.random.default_rng(config.seed)
    seen: set[tuple[int, int, int, int]] = set()
    X_neg: list[np.ndarray] = []
    for k, image in enumerate(negative_images):
        levels = [blocks for _, _, blocks in pyramid_levels(image, config)]
        keys = [(k, lv, wy, wx) for lv, blocks in enumerate(levels)
                for wy, wx in np.ndindex(*window_grid(blocks, config))]
        if not keys:
            raise DatasetError(f"negative image {k} {image.shape[:2]} holds no window of {config.min_window_px} "
                               "px or more: use larger negative images or a smaller min_window_px")
        for i in np.sort(rng.choice(len(keys), min(config.random_negatives_per_image, len(keys)), replace=False)):
            seen.add(keys[i])
            X_neg.append(window_descriptor(levels[keys[i][1]], keys[i][2], keys[i][3], config))
    mining = [(img, None) for img in negative_images] + [(img, np.asarray(b, np.float64).reshape(-1, 4))
                                                         for img, b in scenes]
    w, b = _fit(X_pos, X_neg, config, None)
    added: list[int] = []
    for _ in range(config.hard_negative_rounds):
        hard = _hard_negatives(mining, w, b, seen, config)
        added.append(len(hard))
        if not hard:
            break
        X_neg += hard
        w, b = _fit(X_pos, X_neg, config, (w, b))
    return HogTraining(HogDetector(config, w, b), len(X_pos), len(X_neg), tuple(added))


def _positive_variants(positives: Sequence[np.ndarray], cfg: HogConfig) -> list[np.ndarray]:
    """The positives, turned by quarter turns (``rotate_positives``) and mirrored (``flip_positives``)."""
    out = []
    for p in positives:
        turns = [np.rot90(p, k) for k in range(4)] if cfg.rotate_positives else [p]
        out += [np.ascontiguousarray(t) for t in turns]
        if cfg.flip_positives:
            out += [np.ascontiguousarray(t[:, ::-1]) for t in turns]
    return out


def _fit(X_pos: list[np.ndarray], X_neg: list[np.ndarray], cfg: HogConfig,
         init: tuple[np.ndarray, float] | None) -> tuple[np.ndarray, float]:
    X = np.vstack(X_pos + X_neg)
    y = np.concatenate([np.ones(len(X_pos)), -np.ones(len(X_neg))])
    return fit_linear_svm(X, y, cfg.svm_c, init)


def _hard_negatives(images: Sequence[tuple[np.ndarray, np.ndarray | None]], w: np.ndarray, b: float,
                    seen: set[tuple[int, int, int, int]], cfg: HogConfig) -> list[np.ndarray]:
    """Best-scoring unseen negative windows above ``hard_negative_score``; marks them seen.

    ``images``: ``(image, part boxes or None)``; with boxes, windows overlapping one of them by
    ``scene_negative_iou`` or more are not negatives.
    """
    found: list[tuple[float, tuple[int, int, int, int], np.ndarray]] = []
    for k, (image, parts) in enumerate(images):
        for lv, (sx, sy, blocks) in enumerate(pyramid_levels(image, cfg)):
            s = window_scores(blocks, w, b, cfg)
            wy, wx = np.nonzero(s > cfg.hard_negative_score)
            if parts is not None and len(parts) and len(wy):
                step = cfg.win_stride_px
                boxes = np.column_stack([wx * step * sx, wy * step * sy, np.full(len(wx), cfg.win_size_px * sx),
                                         np.full(len(wx), cfg.win_size_px * sy)])
                free = box_iou(boxes, parts).max(axis=1) < cfg.scene_negative_iou
                wy, wx = wy[free], wx[free]
            for y, x in zip(wy, wx):
                key = (k, lv, int(y), int(x))
                if key not in seen:
                    found.append((float(s[y, x]), key, window_descriptor(blocks, int(y), int(x), cfg)))
    found.sort(key=lambda t: (-t[0], t[1]))
    found = found[:cfg.max_hard_negatives_per_round]
    seen.update(key for _, key, _ in found)
    return [x for _, _, x in found]
