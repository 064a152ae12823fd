"""One :class:`TaskSpec` per model kind: what the shared training loop needs to know.

A task says how to load its dataset (uint8 arrays in memory), which model to
build, its loss, how to reduce outputs for evaluation, its metrics and which
metric decides "best". New kinds (HOG/pose CNNs, a 5-class U-Net…) add a spec
to :data:`TASKS`; the loop in :mod:`binpick.training.trainer` does not change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from binpick.errors import UnknownNameError
from binpick.models.losses import alpha_from_areas, balanced_cross_entropy, mse_loss
from binpick.training import grasp_task as _grasp
from binpick.training import pose_tasks as _pose
from binpick.training.class_weights import class_weights
from binpick.training.config import TrainConfig
from binpick.training.data import DatasetIndex, load_class_maps, load_images, load_masks, load_points

__all__ = ["TASKS", "TaskData", "TaskSpec", "get_task", "locator_metrics", "segmenter_metrics"]

LossFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


@dataclass(frozen=True, eq=False)
class TaskData:
    """A loaded dataset. ``images``: ``(N, H, W, 3)`` uint8; ``targets``: per-task array, first axis N;
    ``extras``: values derived from the data that the loss or model needs (JSON-ready)."""

    images: np.ndarray
    targets: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskSpec:
    """How to train one model kind.

    Attributes:
        kind: the name users type (``binpick train KIND``).
        model_name: registry name of the network.
        load: ``(index, config, train_idx) → TaskData``; ``train_idx`` lets data-derived
            constants (e.g. α) come from the training split only.
        model_kwargs: ``(data, config) → constructor kwargs``.
        make_loss: ``(data) → loss(output, target)``.
        target_tensor: numpy targets batch → tensor fed to the loss.
        reduce_output: network output → what the metric needs (kept for the whole val split).
        metrics: ``(reduced outputs, targets, config) → {name: value}``.
        metric: the key of ``metrics`` that selects the best epoch and drives early stopping.
        higher_is_better: direction of ``metric``.
        flip: ``(x, y, hflip, vflip) → (x, y)`` for per-sample flip masks ``(B,)`` bool, or None.
        photometric: ``(x, generator, config) → x``: colour augmentation of a training batch in [0, 1]
            (labels unchanged), or None.
        augment_batch: ``(x, y, generator) → (x, y)``: a geometric augmentation whose label change
            flips cannot express (seed 001: 90° rotations with the normal and position labels turned to
            match), applied after ``photometric``; or None.
    """

    kind: str
    model_name: str
    load: Callable[[DatasetIndex, TrainConfig, np.ndarray], TaskData]
    model_kwargs: Callable[[TaskData, TrainConfig], dict[str, Any]]
    make_loss: Callable[[TaskData], LossFn]
    target_tensor: Callable[[np.ndarray], torch.Tensor]
    reduce_output: Callable[[torch.Tensor], torch.Tensor]
    metrics: Callable[[torch.Tensor, torch.Tensor, TrainConfig], dict[str, float]]
    metric: str
    higher_is_better: bool
    flip: Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor]] | None
    photometric: Callable[[torch.Tensor, torch.Generator, TrainConfig], torch.Tensor] | None = None
    augment_batch: Callable[[torch.Tensor, torch.Tensor, torch.Generator],
                            tuple[torch.Tensor, torch.Tensor]] | None = None


def _sel(mask: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.where(mask.view(-1, *([1] * (a.dim() - 1))), a, b)


# ----------------------------------------------------------------------------- locator (seed 000 §3.2)


def _load_locator(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray) -> TaskData:
    return TaskData(load_images(index, config.input_size), load_points(index))


def _locator_flip(x, y, hflip, vflip):
    # (m, n) = ((u + 0.5) / W, (v + 0.5) / H), so a flip maps m → 1 − m exactly (see synth.augment.flip_point)
    x = _sel(hflip, x.flip(3), x)
    x = _sel(vflip, x.flip(2), x)
    y = y.clone()
    y[:, 0] = torch.where(hflip, 1 - y[:, 0], y[:, 0])
    y[:, 1] = torch.where(vflip, 1 - y[:, 1], y[:, 1])
    return x, y


def locator_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """Position errors of ``(N, 2)`` predictions: pixels of the ``input_size`` image and normalised units.

    ``px_error``: mean Euclidean error (px); ``mae_px_x`` / ``mae_px_y``: mean absolute error per axis (px);
    ``mae_norm``: mean absolute error of m and n (units of the image size); ``error_norm``: mean Euclidean
    error in (m, n) units.
    """
    d = (pred - target).double()
    scale = torch.tensor(config.input_size, dtype=torch.float64)
    px = d * scale
    return {"px_error": float(px.norm(dim=1).mean()), "mae_px_x": float(px[:, 0].abs().mean()),
            "mae_px_y": float(px[:, 1].abs().mean()), "mae_norm": float(d.abs().mean()),
            "error_norm": float(d.norm(dim=1).mean())}


# ----------------------------------------------------------------------------- segmenter (seed 000 §3.3)


def _load_segmenter(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray) -> TaskData:
    masks = load_masks(index, config.input_size)
    n_classes = max(index.n_classes, int(masks.max()) + 1)
    # eq (18): w_obj·h_obj = the mean object area of a training image, w_back·h_back = the image area
    obj_area = float((masks[train_idx] > 0).sum(axis=(1, 2)).mean())
    image_area = float(masks.shape[1] * masks.shape[2])
    extras = {"alpha": alpha_from_areas(obj_area, image_area), "n_classes": n_classes,
              "mean_object_area_px": obj_area, "image_area_px": image_area}
    return TaskData(load_images(index, config.input_size), masks, extras)


def _segmenter_flip(x, y, hflip, vflip):
    x = _sel(hflip, x.flip(3), x)
    x = _sel(vflip, x.flip(2), x)
    y = _sel(hflip, y.flip(2), y)
    y = _sel(vflip, y.flip(1), y)
    return x, y


def segmenter_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """IoU of ``(N, H, W)`` predicted class ids against the targets, over the whole split.

    ``foreground_iou``: object (any class ≥ 1) vs background; ``mean_iou``: mean over the classes present
    in prediction or target; ``foreground_f1``: the paper's F1 (eq 27) of object pixels.
    """
    p, t = pred.long(), target.long()
    pf, tf = p > 0, t > 0
    inter, union = int((pf & tf).sum()), int((pf | tf).sum())
    fp, fn = int((pf & ~tf).sum()), int((~pf & tf).sum())
    n = int(max(p.max(), t.max())) + 1
    ious = []
    for c in range(n):
        u = int(((p == c) | (t == c)).sum())
        if u:
            ious.append(int(((p == c) & (t == c)).sum()) / u)
    return {"foreground_iou": inter / union if union else 1.0, "mean_iou": float(np.mean(ious)),
            "foreground_f1": 2 * inter / (2 * inter + fp + fn) if (inter + fp + fn) else 1.0}


FOREGROUND_THRESHOLDS = (0.3, 0.5, 0.7, 0.8, 0.85, 0.9, 0.93, 0.95, 0.97, 0.98, 0.99)


def foreground_probability(out: torch.Tensor) -> torch.Tensor:
    """``(N, C, H, W)`` logits → ``(N, H, W)`` probability of any object class (1 − P(background))."""
    return 1.0 - torch.softmax(out, dim=1)[:, 0]


def foreground_metrics(prob: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """Seed 000's pixel F1 (eq 27) of object pixels at the best of :data:`FOREGROUND_THRESHOLDS`.

    The balanced loss (eq 16–18) weighs the rare object pixels by α ≈ 0.97, so its raw output over-states
    the part and argmax (a cut at 0.5) over-segments; the cut that serves the picker is chosen here, on the
    validation split, and saved with the model (``threshold``) for inference. ``foreground_iou`` is at that
    cut. ``prob``: ``(N, H, W)`` from :func:`foreground_probability`.
    """
    tf = target > 0
    best: dict[str, float] | None = None
    for t in FOREGROUND_THRESHOLDS:
        pf = prob > t
        tp, fp, fn = int((pf & tf).sum()), int((pf & ~tf).sum()), int((~pf & tf).sum())
        f1 = 2 * tp / (2 * tp + fp + fn) if (tp + fp + fn) else 1.0
        if best is None or f1 > best["foreground_f1"]:
            best = {"foreground_f1": f1, "foreground_iou": tp / (tp + fp + fn) if (tp + fp + fn) else 1.0,
                    "threshold": t}
    return best


# ----------------------------------------------------------------------------- unet (seed 002 §3.3–4.1)


def _load_classes(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray) -> TaskData:
    """Images and class masks at the input size; a dataset of mixed image sizes is letterboxed (``extras["resize"]``,
    which inference must follow: :func:`binpick.perception.unet_probabilities.class_probabilities`)."""
    images, masks, resize = load_class_maps(index, config.input_size)
    n_classes = max(index.n_classes, int(masks.max()) + 1)
    share = np.bincount(masks[train_idx].ravel(), minlength=n_classes) / masks[train_idx].size
    return TaskData(images, masks,
                    {"n_classes": n_classes, "class_share": share.round(6).tolist(),
                     "class_weights": class_weights(share, config.class_weights).round(6).tolist(),
                     "resize": resize})


def _weighted_cross_entropy(data: TaskData) -> LossFn:
    weight = torch.tensor(data.extras["class_weights"], dtype=torch.float32)
    return lambda out, y: torch.nn.functional.cross_entropy(out, y, weight=weight)


def shuffle_and_contrast(x: torch.Tensor, gen: torch.Generator, config: TrainConfig) -> torch.Tensor:
    """Seed 002 §3.3: per image, shuffle the colour channels (a share ``config.channel_shuffle`` of the
    images) and scale the contrast about the image mean by a factor drawn from ``config.contrast``.
    ``x``: ``(B, 3, H, W)`` in [0, 1]."""
    b, contrast = x.shape[0], config.contrast
    perms = torch.stack([torch.randperm(3, generator=gen) for _ in range(b)])
    keep = torch.rand(b, generator=gen) >= config.channel_shuffle
    perms[keep] = torch.arange(3)
    x = torch.stack([x[i, perms[i]] for i in range(b)])
    factor = contrast[0] + (contrast[1] - contrast[0]) * torch.rand(b, 1, 1, 1, generator=gen)
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    return ((x - mean) * factor + mean).clamp_(0.0, 1.0)


def re_expose(x: torch.Tensor, gen: torch.Generator, config: TrainConfig) -> torch.Tensor:
    """Scale a share ``config.exposure_share`` of the images so that their mean level is drawn from
    ``config.exposure_mean``, then quantise to 8 bits. ``x``: ``(B, 3, H, W)`` in [0, 1].

    The cell's weak light dims the whole scene about five times; photos cut out under strong light
    and pasted on weak-light backgrounds never show a dim part, so the networks learn it here.
    """
    if config.exposure_share <= 0.0:
        return x
    b = x.shape[0]
    pick = torch.rand(b, generator=gen) < config.exposure_share
    lo, hi = config.exposure_mean
    target = lo + (hi - lo) * torch.rand(b, generator=gen)
    gain = torch.where(pick, target / x.mean(dim=(1, 2, 3)).clamp_min(1e-3), torch.ones(b))
    out = (x * gain.view(b, 1, 1, 1)).clamp_(0.0, 1.0)
    return torch.where(pick.view(b, 1, 1, 1), torch.round(out * 255.0) / 255.0, x)


# ----------------------------------------------------------------------------- seed 001 §4.2–4.3 (pose_tasks)


def _pose_load(fn):
    return lambda index, config, train_idx: TaskData(*fn(index, config, train_idx))


def _normal_spec() -> TaskSpec:
    """Seed 001 §4.2.1: patch → normal; MSE (eq 4.7), 8-fold augmentation, best by mean angle error."""
    return TaskSpec(
        kind="normal", model_name="normal", load=_pose_load(_pose.load_normal),
        model_kwargs=lambda data, cfg: _pose.normal_kwargs(data.extras, cfg),
        make_loss=lambda data: mse_loss,
        target_tensor=lambda y: torch.from_numpy(y),
        reduce_output=lambda out: out,
        metrics=_pose.normal_metrics, metric="angle_deg", higher_is_better=False, flip=None,
        augment_batch=_pose.augment_normal_batch,
    )


def _position_spec() -> TaskSpec:
    """Seed 001 §4.2.2: patch → (k_d, x_bo/w, y_bo/h); MSE in units of the label spread, 8-fold
    augmentation, best by the mean position error in millimetres."""
    return TaskSpec(
        kind="position", model_name="position", load=_pose_load(_pose.load_position),
        model_kwargs=lambda data, cfg: _pose.position_kwargs(data.extras, cfg),
        make_loss=lambda data: _pose.position_loss(data.extras["out_scale"]),
        target_tensor=lambda y: torch.from_numpy(y),
        reduce_output=lambda out: out,
        metrics=_pose.position_metrics, metric="position_mm", higher_is_better=False, flip=None,
        augment_batch=_pose.augment_position_batch,
    )


def _occlusion_spec() -> TaskSpec:
    """Seed 001 §4.3: pair patch → left / right / same; cross-entropy (eq 4.23), 4-fold augmentation,
    best by accuracy."""
    return TaskSpec(
        kind="occlusion", model_name="occlusion", load=_pose_load(_pose.load_occlusion),
        model_kwargs=lambda data, cfg: _pose.occlusion_kwargs(data.extras, cfg),
        make_loss=lambda data: torch.nn.functional.cross_entropy,
        target_tensor=lambda y: torch.from_numpy(y).long(),
        reduce_output=lambda out: out.argmax(1),
        metrics=_pose.occlusion_metrics, metric="accuracy", higher_is_better=True, flip=None,
        augment_batch=_pose.augment_occlusion_batch,
    )


def _grasp_spec() -> TaskSpec:
    """Seed 003 §III-B: grasp patch → 18 per-angle success logits; binary cross-entropy on the tried bin
    only, 8-fold augmentation with the bin turned to match, best by the validation AUC."""
    return TaskSpec(
        kind="grasp", model_name="grasp", load=_pose_load(_grasp.load_grasp),
        model_kwargs=lambda data, cfg: _grasp.grasp_kwargs(data.extras, cfg),
        make_loss=lambda data: _grasp.grasp_loss(data.extras["outcome_weights"]),
        target_tensor=lambda y: torch.from_numpy(y),
        reduce_output=lambda out: out,
        metrics=_grasp.grasp_metrics, metric="auc", higher_is_better=True, flip=None,
        augment_batch=_grasp.augment_grasp_batch,
    )


TASKS: dict[str, TaskSpec] = {
    "locator": TaskSpec(
        kind="locator", model_name="locator", load=_load_locator,
        model_kwargs=lambda data, cfg: {"input_size": cfg.input_size[0], "exposure_norm": cfg.exposure_norm},
        make_loss=lambda data: mse_loss,
        target_tensor=lambda y: torch.from_numpy(y),
        reduce_output=lambda out: out,
        metrics=locator_metrics, metric="px_error", higher_is_better=False, flip=_locator_flip,
        photometric=re_expose,
    ),
    "segmenter": TaskSpec(
        kind="segmenter", model_name="segmenter", load=_load_segmenter,
        model_kwargs=lambda data, cfg: {"n_classes": int(data.extras["n_classes"]), "exposure_norm": cfg.exposure_norm},
        make_loss=lambda data: (lambda out, y, a=float(data.extras["alpha"]): balanced_cross_entropy(out, y, a)),
        target_tensor=lambda y: torch.from_numpy(y).long(),
        reduce_output=foreground_probability,
        metrics=foreground_metrics, metric="foreground_f1", higher_is_better=True, flip=_segmenter_flip,
        photometric=re_expose,
    ),
    "unet": TaskSpec(
        kind="unet", model_name="unet", load=_load_classes,
        model_kwargs=lambda data, cfg: {"n_classes": int(data.extras["n_classes"])},
        make_loss=_weighted_cross_entropy,  # §4.1: categorical cross-entropy (optionally class-weighted)
        target_tensor=lambda y: torch.from_numpy(y).long(),
        reduce_output=lambda out: out.argmax(1).to(torch.uint8),
        metrics=segmenter_metrics, metric="mean_iou", higher_is_better=True, flip=_segmenter_flip,
        photometric=shuffle_and_contrast,
    ),
    "normal": _normal_spec(),  # seed 001
    "position": _position_spec(),
    "occlusion": _occlusion_spec(),
    "grasp": _grasp_spec(),  # seed 003
}


def get_task(kind: str) -> TaskSpec:
    """The :class:`TaskSpec` of ``kind``; :class:`UnknownNameError` lists the valid kinds."""
    if kind not in TASKS:
        raise UnknownNameError("model kind", kind, TASKS)
    return TASKS[kind]
