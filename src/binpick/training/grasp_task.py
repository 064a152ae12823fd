"""The training pieces of seed 003's grasp-angle network (§III-B): data, loss, metrics, augmentation.

:mod:`binpick.training.tasks` wraps them into the ``grasp``
:class:`~binpick.training.tasks.TaskSpec`; the shared loop does the rest.

Dataset
-------
A binpick dataset folder (``manifest.json`` with ``"complete": true``,
``labels.jsonl``; :mod:`binpick.training.data`), one grasp attempt per line::

    {"file": "images/000000.png", "angle_bin": 7, "success": 1, "theta_rad": 1.2217, ...}

* ``file``: the RGB patch centred on the grasp position (square; resized to
  ``input_size`` at load);
* ``angle_bin``: the tried attitude, ``0 … 17`` (bin ``k`` is ``k · 10°``,
  :mod:`binpick.perception.grasp_angles`); when absent it is
  ``angle_to_bin(theta_rad)``;
* ``success``: ``1`` / ``0`` (or ``true`` / ``false``): did the grasp hold;
* other keys are ignored (``extras.bin_theta_mismatches`` counts lines whose
  ``theta_rad`` falls in another bin than ``angle_bin``).

Targets: ``(N, 2)`` float32, column 0 the tried bin, column 1 the outcome.

Loss (Pinto & Gupta 2016, §III-B's "(180/θ)-way binary classification")
-------------------------------------------------------------------------
Each attempt tried one angle, so it says nothing about the other 17: the loss
is the binary cross-entropy with logits of the tried bin's output only
(:func:`tried_logits`), and the other outputs get no gradient from it. The
paper's "softmax" is read as this per-output sigmoid: a softmax over the 18
angles would need the label of every angle. ``TrainConfig.class_weights``
weighs successes against failures (``"inverse"``: the two outcomes weigh alike
in total, for datasets where successes are rare; ``"inverse_sqrt"``; ``"none"``).

Augmentation
------------
Each training patch gets one of the eight symmetries of a square, drawn
uniformly, and its tried bin the matching permutation
(:func:`binpick.synth.grasp_augment.transform_grasp_bin`: a flip maps
``k → (18 − k) mod 18``, a quarter turn adds 9); the outcome is kept.

Metrics and "best"
------------------
``auc``: the area under the ROC curve of the tried bin's success probability
(the chance that a random success scores above a random failure) — the grasp is
the argmax over all patches and angles, so what matters is how the network ranks
attempts, and AUC does not depend on a threshold or on the success rate. It
selects the best epoch. ``accuracy`` (threshold 0.5), ``balanced_accuracy``,
``precision``, ``recall`` and the split's ``success_rate`` come with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from binpick.errors import ConfigError, DatasetError
from binpick.perception.grasp_angles import N_ANGLE_BINS, angle_to_bin
from binpick.synth.grasp_augment import GRASP_SYMMETRIES, grasp_bin_permutation
from binpick.training.class_weights import class_weights
from binpick.training.config import TrainConfig
from binpick.training.data import DatasetIndex, load_images
from binpick.training.pose_tasks import apply_symmetries

__all__ = [
    "augment_grasp_batch", "binary_auc", "grasp_kwargs", "grasp_loss", "grasp_metrics", "load_grasp",
    "parse_grasp_label", "tried_logits",
]

_FIX = ("each label line needs \"file\", \"success\" (0 or 1) and \"angle_bin\" (0 … 17) or \"theta_rad\" "
        "(see binpick.training.grasp_task)")


def parse_grasp_label(label: dict[str, Any], line: int) -> tuple[int, int, bool]:
    """``(angle_bin, success, theta_mismatch)`` of one label line (``line``: its 1-based number, for errors).

    Raises:
        DatasetError: no outcome, no angle, or values out of range.
    """
    where = f"label line {line}"
    s = label.get("success")
    if isinstance(s, bool) or (isinstance(s, int | float) and s in (0, 1)):
        success = int(s)
    else:
        raise DatasetError(f"{where} has success={s!r}, not 0 / 1: {_FIX}")
    theta = label.get("theta_rad")
    if theta is not None and not (isinstance(theta, int | float) and not isinstance(theta, bool)
                                  and np.isfinite(theta)):
        raise DatasetError(f"{where} has theta_rad={theta!r}, not a finite angle in radians: {_FIX}")
    k = label.get("angle_bin")
    if k is None:
        if theta is None:
            raise DatasetError(f"{where} has neither angle_bin nor theta_rad: {_FIX}")
        return int(angle_to_bin(float(theta))), success, False
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < N_ANGLE_BINS:
        raise DatasetError(f"{where} has angle_bin={k!r}, not an integer 0 … {N_ANGLE_BINS - 1}: {_FIX}")
    return k, success, theta is not None and int(angle_to_bin(float(theta))) != k


def _square_input(config: TrainConfig) -> int:
    w, h = config.input_size
    if w != h:
        raise ConfigError(f"the grasp network takes square patches; input_size is {w}x{h}: make it square "
                          f"(input_size={w},{w})", setting=("input_size", f"{w},{w}"), scope="training")
    return w


def load_grasp(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``(patches (N, S, S, 3) uint8, targets (N, 2) float32 [angle_bin, success], extras)`` of a grasp dataset.

    ``extras``: the training split's attempts, successes and success rate, attempts per bin, the
    outcome weights ``[failure, success]`` of ``config.class_weights`` and the theta/bin mismatches.
    """
    s = _square_input(config)
    if "success" not in index.labels[0]:
        raise DatasetError(f"{index.root} has no \"success\" labels, so it is not a grasp dataset: {_FIX}")
    rows = [parse_grasp_label(lb, i + 1) for i, lb in enumerate(index.labels)]
    targets = np.asarray([[k, ok] for k, ok, _ in rows], np.float32)
    tr = targets[np.asarray(train_idx, np.int64)]
    n_ok = int(tr[:, 1].sum())
    share = np.array([len(tr) - n_ok, n_ok], np.float64) / max(len(tr), 1)
    weights = class_weights(share, config.class_weights)
    extras = {"n_angle_bins": N_ANGLE_BINS, "train_attempts": len(tr), "train_successes": n_ok,
              "train_success_rate": round(float(share[1]), 6),
              "train_attempts_per_bin": np.bincount(tr[:, 0].astype(np.int64), minlength=N_ANGLE_BINS).tolist(),
              "outcome_weights": weights.round(6).tolist(), "class_weights": config.class_weights,
              "bin_theta_mismatches": int(sum(m for _, _, m in rows))}
    return load_images(index, (s, s)), targets, extras


def grasp_kwargs(extras: dict[str, Any], config: TrainConfig) -> dict[str, Any]:
    """Constructor kwargs of the ``grasp`` network: the input size (the widths keep their defaults)."""
    return {"input_size": _square_input(config), "n_outputs": int(extras.get("n_angle_bins", N_ANGLE_BINS))}


def tried_logits(out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``(B,)`` logits of the tried bins: ``out[i, y[i, 0]]`` of ``(B, 18)`` outputs and ``(B, 2)`` targets."""
    return out.gather(1, y[:, :1].long()).squeeze(1)


def grasp_loss(outcome_weights: list[float] | None = None):
    """Binary cross-entropy with logits on the tried bin's output only (the other outputs get no gradient).

    Args:
        outcome_weights: ``[failure, success]`` weights (``extras["outcome_weights"]``); None: 1 and 1.
            The loss is the weighted mean ``Σ w_i ℓ_i / N``.
    """
    w = torch.tensor(outcome_weights if outcome_weights is not None else [1.0, 1.0], dtype=torch.float32)

    def loss(out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        target = y[:, 1].to(out.dtype)
        per = F.binary_cross_entropy_with_logits(tried_logits(out, y), target, reduction="none")
        return (per * w.to(out.dtype)[y[:, 1].long()]).mean()

    return loss


def binary_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (Mann–Whitney U / (n⁺ n⁻), ties count ½); 0.5 when a class is absent."""
    s = np.asarray(scores, np.float64)
    t = np.asarray(labels).astype(bool)
    n_pos, n_neg = int(t.sum()), int((~t).sum())
    if n_pos == 0 or n_neg == 0:
        return 0.5
    order = np.argsort(s, kind="mergesort")
    ranks = np.empty(len(s), np.float64)
    sorted_s = s[order]
    # average ranks (1-based) over runs of equal scores
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_s)) + 1]
    ends = np.r_[starts[1:], len(s)]
    for a, b in zip(starts, ends):
        ranks[order[a:b]] = (a + b + 1) / 2.0
    return float((ranks[t].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def grasp_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """Metrics of the tried bins' success predictions: ``pred`` ``(N, 18)`` logits, ``target`` ``(N, 2)``.

    ``auc`` (selects the best epoch), ``accuracy`` at probability 0.5, ``balanced_accuracy`` (mean of the
    recalls of successes and failures), ``precision`` and ``recall`` of predicted successes (1 when
    undefined), ``success_rate`` of the split and ``predicted_success_rate``.
    """
    p = torch.sigmoid(tried_logits(pred.double(), target)).numpy()
    t = target[:, 1].numpy() > 0.5
    yes = p >= 0.5
    tp, fp, fn = int((yes & t).sum()), int((yes & ~t).sum()), int((~yes & t).sum())
    tn = len(t) - tp - fp - fn
    rec_pos = tp / (tp + fn) if tp + fn else 1.0
    rec_neg = tn / (tn + fp) if tn + fp else 1.0
    return {"auc": binary_auc(p, t), "accuracy": float((yes == t).mean()),
            "balanced_accuracy": 0.5 * (rec_pos + rec_neg), "precision": tp / (tp + fp) if tp + fp else 1.0,
            "recall": rec_pos, "success_rate": float(t.mean()), "predicted_success_rate": float(yes.mean())}


_PERMS = torch.from_numpy(np.stack([grasp_bin_permutation(g) for g in GRASP_SYMMETRIES]))  # (8, 18)


def augment_grasp_batch(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator | None
                        ) -> tuple[torch.Tensor, torch.Tensor]:
    """8-fold augmentation of a grasp batch: patch ``i`` by a drawn symmetry, its tried bin by the matching
    permutation (:func:`~binpick.synth.grasp_augment.transform_grasp_bin`); the outcome is kept."""
    which = torch.randint(len(GRASP_SYMMETRIES), (len(x),), generator=gen)
    y = y.clone()
    y[:, 0] = _PERMS[which, y[:, 0].long()].to(y.dtype)
    return apply_symmetries(x, which, GRASP_SYMMETRIES), y
