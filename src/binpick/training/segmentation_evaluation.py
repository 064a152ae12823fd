"""A trained U-Net (``binpick train unet``) scored on a labelled bin folder (``binpick bins capture`` or
``binpick bins import``): seed 002's measurements on any dataset, of any image sizes.

Each image goes through the network at its input size (letterboxed or stretched, as the model was
trained: ``train_config.json`` ``extras.resize``), the class probabilities come back to the image's own
size, and everything is scored there:

* pixel IoU of every label (background, each class's surface and border), of each object class
  (its surface and border together) and of the foreground (any object class), over all pixels of
  the set (a confusion matrix, so large images weigh more);
* instances by :func:`binpick.perception.watershed_instances.split_instances`, matched one-to-one
  to the true ones at IoU >= ``iou_min`` (:func:`binpick.perception.instance_f1.match_instances`):
  TP, FP, FN and seed 002's Table 2 F1 (the mean over images of eq (1)), class-aware (a match needs the
  right class as well) and class-agnostic (the unet-watershed bench's), and the F1 of the pooled counts;
* COCO mask and box AP (:class:`binpick.perception.mask_ap.MaskApAccumulator`), each instance scored
  by the mean probability of its class over its pixels; class-aware and class-agnostic.

True instances smaller than ``min_gt_area_px`` pixels, or than ``min_gt_area_ratio`` × the image's
median true instance, are ignored (slivers under other parts). An image that cannot be read, or whose
labels do not fit it, is skipped with its reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.errors import ConfigError, DatasetError, UnknownNameError
from binpick.models.predictor import Predictor
from binpick.perception.instance_f1 import f1_score, match_instances
from binpick.perception.mask_ap import Instance as ApInstance
from binpick.perception.mask_ap import MaskApAccumulator, instances_from_ids
from binpick.perception.unet_probabilities import RESIZE_MODES, class_probabilities
from binpick.perception.watershed_instances import Instance, WatershedConfig, split_instances
from binpick.training.data import DatasetIndex, read_index

__all__ = ["SegmentationEvalConfig", "evaluate_segmentation", "model_resize_mode", "score_dataset"]

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SegmentationEvalConfig:
    """How a U-Net is scored.

    Attributes:
        watershed: the instance post-processing (its ``mode`` etc.).
        iou_min: IoU a predicted and a true instance need to match, in (0, 1].
        min_gt_area_px: true instances with fewer visible pixels are ignored (the bench: 300).
        min_gt_area_ratio: true instances smaller than this share of the image's median true instance
            are ignored too (a rule of the image's own scale; 0 = off).
        resize: ``"auto"`` (as the model was trained), ``"letterbox"`` or ``"stretch"``.
        mask_ap: compute COCO AP (a few seconds more).
        threads: inference threads.
        max_images: score only the first N images (None = all).
    """

    watershed: WatershedConfig = field(default_factory=WatershedConfig)
    iou_min: float = 0.5
    min_gt_area_px: int = 300
    min_gt_area_ratio: float = 0.0
    resize: str = "auto"
    mask_ap: bool = True
    threads: int = 2
    max_images: int | None = None

    def __post_init__(self) -> None:
        if not 0.0 < float(self.iou_min) <= 1.0:
            raise ConfigError(f"iou_min must be in (0, 1], got {self.iou_min}")
        if int(self.min_gt_area_px) < 0 or not 0.0 <= float(self.min_gt_area_ratio) <= 1.0:
            raise ConfigError(f"min_gt_area_px must be >= 0 pixels and min_gt_area_ratio a share in [0, 1], "
                              f"got {self.min_gt_area_px} and {self.min_gt_area_ratio}")
        if self.resize not in ("auto", *RESIZE_MODES):
            raise UnknownNameError("resize mode", self.resize, ("auto", *RESIZE_MODES))
        if int(self.threads) < 1:
            raise ConfigError(f"threads must be >= 1, got {self.threads}")
        if self.max_images is not None and int(self.max_images) < 1:
            raise ConfigError(f"max_images must be >= 1 or None, got {self.max_images}")


def model_resize_mode(model_dir: Path) -> str:
    """How the model in ``model_dir`` saw its training images: ``train_config.json`` ``extras.resize``
    (``"stretch"`` for a model trained before letterboxing existed, or without that file)."""
    try:
        extras = json.loads((Path(model_dir) / "train_config.json").read_text()).get("extras", {})
    except (OSError, ValueError):
        return "stretch"
    mode = extras.get("resize", "stretch")
    return mode if mode in RESIZE_MODES else "stretch"


@dataclass(frozen=True)
class _Classes:
    """The dataset's labels: ``n_obj`` object classes, label names, object class names."""

    n_obj: int
    label_names: tuple[str, ...]
    object_names: tuple[str, ...]

    @classmethod
    def of(cls, index: DatasetIndex) -> _Classes:
        m = index.manifest
        n_obj = int(m.get("n_object_classes") or (index.n_classes - 1) // 2)
        if n_obj < 1:
            raise DatasetError(f"{index.root}/manifest.json names no object classes: capture or import the "
                               "bins again")
        names = {int(k): str(v) for k, v in m.get("classes", {}).items()}
        labels = ("background", *(names.get(k, f"class {k}") for k in range(1, 2 * n_obj + 1)))
        by_id = {int(v): str(k) for k, v in m.get("classes_by_part", {}).items()}
        objects = tuple(by_id.get(k, labels[k].removesuffix(" surface")) for k in range(1, n_obj + 1))
        return cls(n_obj, labels, objects)


def _read_sample(root: Path, label: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """``(rgb, class mask, instance ids)`` of one label line, or why it cannot be scored."""
    missing = [k for k in ("file", "mask", "instances", "instance_class") if k not in label]
    if missing:
        return f"label line lacks {', '.join(missing)}"
    bgr = cv2.imread(str(root / label["file"]), cv2.IMREAD_COLOR)
    if bgr is None:
        return "missing or unreadable image"
    mask = cv2.imread(str(root / label["mask"]), cv2.IMREAD_UNCHANGED)
    ids = cv2.imread(str(root / label["instances"]), cv2.IMREAD_UNCHANGED)
    if mask is None or mask.ndim != 2 or ids is None or ids.ndim != 2:
        return "missing or unreadable mask or instance image"
    if mask.shape != bgr.shape[:2] or ids.shape != bgr.shape[:2]:
        return (f"labels are {mask.shape[1]}x{mask.shape[0]} px, the image {bgr.shape[1]}x{bgr.shape[0]} px")
    return np.ascontiguousarray(bgr[..., ::-1]), mask.astype(np.int64), ids.astype(np.int32)


def _ignored(ids: np.ndarray, instance_class: dict[int, int], cfg: SegmentationEvalConfig) -> set[int]:
    """True ids not scored: without a class (clutter), or smaller than the config's limits."""
    found, area = np.unique(ids[ids > 0], return_counts=True)
    floor = float(cfg.min_gt_area_px)
    classed = np.isin(found, list(instance_class))
    if cfg.min_gt_area_ratio > 0 and classed.any():
        floor = max(floor, float(cfg.min_gt_area_ratio) * float(np.median(area[classed])))
    return {int(i) for i, a, c in zip(found, area, classed) if a < floor or not c}


def _only(labels: np.ndarray, keep: set[int]) -> np.ndarray:
    return np.where(np.isin(labels, list(keep)), labels, 0) if keep else np.zeros_like(labels)


def _class_aware_counts(pred: np.ndarray, instances: list[Instance], gt: np.ndarray, gt_class: dict[int, int],
                        ignore: set[int], surfaces: list[int], iou_min: float) -> tuple[int, int, int]:
    """TP, FP, FN summed over the object classes, each matched on its own (ignored ids in every class)."""
    total = np.zeros(3, int)
    for k, c in enumerate(surfaces, start=1):
        pred_k = _only(pred, {i.label for i in instances if i.class_id == c})
        gt_k = _only(gt, {i for i, v in gt_class.items() if v == k} | ignore)
        total += match_instances(pred_k, gt_k, iou_min, ignore)
    return int(total[0]), int(total[1]), int(total[2])


def _ap_predictions(pred: np.ndarray, instances: list[Instance], probs: np.ndarray, n_obj: int,
                    agnostic: bool) -> list[ApInstance]:
    """The watershed's instances as scored detections: the mean probability of its class (or of any object
    class) over its pixels."""
    out = []
    for inst in instances:
        region = pred == inst.label
        k = inst.class_id
        p = probs[region]
        score = float((1.0 - p[:, 0]).mean()) if agnostic else float((p[:, k] + p[:, n_obj + k]).mean())
        u0, v0, w, h = inst.bbox_xywh
        out.append(ApInstance(region, np.float32([u0, v0, u0 + w, v0 + h]), score, 1 if agnostic else k))
    return out


def _iou(cm: np.ndarray) -> np.ndarray:
    """Per-label IoU of a confusion matrix ``cm[true, pred]``; NaN where the label is in neither."""
    inter = np.diag(cm).astype(np.float64)
    union = cm.sum(0) + cm.sum(1) - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / np.maximum(union, 1), np.nan)


def _merge(cm: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """The confusion matrix of label groups (``groups[label]`` = its group)."""
    g = int(groups.max()) + 1
    out = np.zeros((g, g), cm.dtype)
    np.add.at(out, (groups[:, None], groups[None, :]), cm)
    return out


def _finite(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _counts(tp: int, fp: int, fn: int) -> dict[str, int | float]:
    return {"tp": tp, "fp": fp, "fn": fn, "f1": f1_score(tp, fp, fn)}


def evaluate_segmentation(model_dir: Path, data_dir: Path, cfg: SegmentationEvalConfig | None = None,
                          progress: Progress | None = None) -> dict[str, Any]:
    """Score the U-Net in ``model_dir`` on the labelled bin folder ``data_dir`` (see the module docstring).

    Args:
        progress: ``(images done, images to do)`` after each image.

    Returns:
        :func:`score_dataset`'s dict plus ``model``, ``resize`` and ``input_size``.

    Raises:
        DatasetError: not a labelled folder, or nothing in it could be scored. ConfigError: the model's
            classes are not the dataset's.
    """
    cfg = cfg or SegmentationEvalConfig()
    index = read_index(Path(data_dir), cfg.max_images, min_samples=1)
    n_labels = 2 * _Classes.of(index).n_obj + 1
    model = Predictor.load(Path(model_dir), threads=int(cfg.threads))
    model_classes = int(model.info.get("kwargs", {}).get("n_classes", n_labels))
    if model_classes != n_labels:
        raise ConfigError(f"the model in {model_dir} has {model_classes} classes but {data_dir} has {n_labels} "
                          f"({(n_labels - 1) // 2} object classes): score it on a dataset of the classes it was "
                          "trained on")
    resize = model_resize_mode(Path(model_dir)) if cfg.resize == "auto" else cfg.resize
    r = score_dataset(index, lambda rgb: class_probabilities(model, rgb, resize), cfg, progress)
    return {"model": str(model_dir), "resize": resize,
            "input_size": list(model.input_size) if model.input_size else None, **r}


def score_dataset(index: DatasetIndex, predict: Callable[[np.ndarray], np.ndarray], cfg: SegmentationEvalConfig,
                  progress: Progress | None = None) -> dict[str, Any]:
    """Score ``predict`` (``(H, W, 3)`` uint8 RGB → ``(H, W, C)`` class probabilities) on a labelled folder.

    Returns:
        A JSON-ready dict: ``images_scored``, ``images_skipped`` (file → reason), ``foreground_iou``,
        ``mean_iou`` (over the labels present), ``iou_per_class`` / ``iou_per_object_class`` (name → IoU),
        ``instance_f1`` / ``instance_f1_agnostic`` (Table 2: the mean over images), ``instances`` /
        ``instances_agnostic`` (pooled ``tp``, ``fp``, ``fn``, ``f1``), ``n_true_instances``,
        ``n_predicted_instances``, ``mask_ap`` / ``mask_ap_agnostic`` (COCO: ``segm_ap``, ``segm_ap50``,
        ``segm_ap75``, ``bbox_ap`` …; None without ``cfg.mask_ap``), ``images`` (one row per image),
        ``image_sizes`` (smallest and largest ``[w, h]``), ``data``, ``config``, ``seconds``.

    Raises:
        DatasetError: nothing could be scored.
    """
    t0 = time.perf_counter()
    classes = _Classes.of(index)
    n_labels = 2 * classes.n_obj + 1
    surfaces = list(range(1, classes.n_obj + 1))
    borders = list(range(classes.n_obj + 1, n_labels))
    cm = np.zeros((n_labels, n_labels), np.int64)
    ap, ap_agnostic = MaskApAccumulator(), MaskApAccumulator()
    rows, skipped = [], {}
    n_true = n_pred = 0
    for i, label in enumerate(index.labels):
        sample = _read_sample(index.root, label)
        name = str(label.get("file", f"line {i + 1}"))
        if isinstance(sample, str):
            skipped[name] = sample
        else:
            rgb, mask, gt = sample
            if mask.max(initial=0) >= n_labels:
                skipped[name] = f"mask has label {int(mask.max())}, the dataset only {n_labels} labels"
            else:
                probs = predict(rgb)
                class_map = probs.argmax(axis=2).astype(np.int32)
                cm += np.bincount((mask * n_labels + class_map).ravel(), minlength=n_labels ** 2).reshape(
                    n_labels, n_labels)
                pred, instances = split_instances(class_map, surfaces, borders, cfg.watershed)
                gt_class = {int(k): int(v) for k, v in label["instance_class"].items()}
                ignore = _ignored(gt, gt_class, cfg)
                tp_a, fp_a, fn_a = match_instances(pred, gt, cfg.iou_min, ignore)
                tp, fp, fn = _class_aware_counts(pred, instances, gt, gt_class, ignore, surfaces, cfg.iou_min)
                n_true += tp_a + fn_a
                n_pred += len(instances)
                if cfg.mask_ap:
                    targets = instances_from_ids(gt, {k: v for k, v in gt_class.items() if k not in ignore},
                                                 min_pixels=1)
                    ap.add(targets, _ap_predictions(pred, instances, probs, classes.n_obj, agnostic=False))
                    ap_agnostic.add(dataclasses.replace(targets, labels=np.ones_like(targets.labels)),
                                    _ap_predictions(pred, instances, probs, classes.n_obj, agnostic=True))
                rows.append({"file": name, **({"source": label["source"]} if "source" in label else {}),
                             "size_wh": [int(rgb.shape[1]), int(rgb.shape[0])], "n_true": tp_a + fn_a,
                             "n_predicted": len(instances), "tp": tp, "fp": fp, "fn": fn,
                             "f1": f1_score(tp, fp, fn), "tp_agnostic": tp_a, "fp_agnostic": fp_a,
                             "fn_agnostic": fn_a, "f1_agnostic": f1_score(tp_a, fp_a, fn_a)})
        if progress:
            progress(i + 1, len(index.labels))
    if not rows:
        raise DatasetError(f"none of the {len(index.labels)} images of {index.root} could be scored ({skipped}): "
                           "capture or import the bins again")
    iou = _iou(cm)
    groups = np.array([0, *surfaces, *surfaces])
    obj_iou = _iou(_merge(cm, groups))
    fg = _iou(_merge(cm, (groups > 0).astype(int)))[1]
    totals = {k: int(sum(r[k] for r in rows))
              for k in ("tp", "fp", "fn", "tp_agnostic", "fp_agnostic", "fn_agnostic")}
    sizes = np.array([r["size_wh"] for r in rows])
    return {
        "data": str(index.root), "images_scored": len(rows), "images_skipped": skipped,
        "image_sizes": {"min_wh": sizes.min(0).tolist(), "max_wh": sizes.max(0).tolist()},
        "foreground_iou": _finite(fg), "mean_iou": _finite(float(np.nanmean(iou))),
        "iou_per_class": {n: _finite(v) for n, v in zip(classes.label_names, iou)},
        "iou_per_object_class": {n: _finite(v) for n, v in zip(classes.object_names, obj_iou[1:])},
        "instance_f1": float(np.mean([r["f1"] for r in rows])),
        "instance_f1_agnostic": float(np.mean([r["f1_agnostic"] for r in rows])),
        "instances": _counts(totals["tp"], totals["fp"], totals["fn"]),
        "instances_agnostic": _counts(totals["tp_agnostic"], totals["fp_agnostic"], totals["fn_agnostic"]),
        "n_true_instances": n_true, "n_predicted_instances": n_pred,
        "mask_ap": {k: _finite(v) for k, v in ap.result(classes.n_obj).items()} if cfg.mask_ap else None,
        "mask_ap_agnostic": {k: _finite(v) for k, v in ap_agnostic.result(1).items()} if cfg.mask_ap else None,
        "images": rows, "config": dataclasses.asdict(cfg), "seconds": time.perf_counter() - t0,
    }
