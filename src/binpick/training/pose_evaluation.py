"""Seed 001's pose and occlusion CNNs measured on a held-out dataset folder (thesis §3's grip tolerance).

* :func:`evaluate_pose_models`: the normal and position CNNs on a pose dataset
  (``binpick.collect.pose_captures``), through the run-time estimate
  (:class:`~binpick.perception.pose_estimate.PoseEstimator`,
  :func:`~binpick.perception.pose_estimate.estimate_pose`): normal error in
  degrees, position error in millimetres, camera frame (OpenCV axes), with the
  base frame as a check.
* :func:`evaluate_occlusion_model`: the occlusion CNN on an occlusion dataset,
  accuracy and confusion matrix over
  :data:`~binpick.perception.occlusion_pairs.OCCLUSION_LABELS`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from binpick.errors import DatasetError
from binpick.models.predictor import Predictor
from binpick.perception.occlusion_pairs import OCCLUSION_LABELS
from binpick.perception.pose_estimate import PoseEstimator, estimate_pose, intrinsics_from_label, normal_angle_deg
from binpick.training.data import load_images, read_index

__all__ = ["evaluate_occlusion_model", "evaluate_pose_models"]


def _stats(values: np.ndarray, tolerance: float, unit: str) -> dict[str, float]:
    v = np.asarray(values, np.float64)
    return {f"mean_{unit}": float(v.mean()), f"median_{unit}": float(np.median(v)),
            f"p95_{unit}": float(np.percentile(v, 95)), f"max_{unit}": float(v.max()),
            f"within_{tolerance:g}{unit}": float(np.mean(v <= tolerance))}


def evaluate_pose_models(normal_dir: Path, position_dir: Path, data_dir: Path,
                         indices: Sequence[int] | np.ndarray | None = None, threads: int = 1,
                         normal_tolerance_deg: float = 7.0, position_tolerance_mm: float = 6.0,
                         tta: bool = True) -> dict[str, Any]:
    """Normal error (degrees) and position error (millimetres) of the two CNNs on a pose dataset.

    Each sample's stored patch goes through both networks, the outputs through
    :func:`~binpick.perception.pose_estimate.estimate_pose` with the sample's
    box, intrinsics and camera pose, and the result is compared with the truth
    the capture logged: the normal and the part origin in the camera frame, and
    both in the base frame (the same magnitudes: the camera-to-base transform is
    rigid, so base-frame errors are reported only as a check).

    Args:
        normal_dir, position_dir: trained model folders (``binpick train normal|position``).
        data_dir: a pose dataset (:func:`binpick.collect.pose_captures.capture_pose_dataset`), ideally
            captured with another seed than the training data.
        indices: samples to use (e.g. the trainer's validation split); None = all.
        normal_tolerance_deg, position_tolerance_mm: the grip tolerance (thesis §3: ±7°, ±6 mm)
            for the ``within_…`` shares.
        tta: average over the eight patch symmetries (:meth:`PoseEstimator.predict_patches
            <binpick.perception.pose_estimate.PoseEstimator.predict_patches>`).

    Returns:
        ``{"n", "normal": {mean_deg, median_deg, p95_deg, max_deg, within_7deg},
        "position": {mean_mm, …, within_6mm}, "depth": {…mm}, "lateral": {…mm},
        "base_frame": {"normal_mean_deg", "position_mean_mm"}, "ms_per_patch"}``.
    """
    index = read_index(Path(data_dir))
    labels = list(index.labels)
    if "normal" not in labels[0] or "position" not in labels[0]:
        raise DatasetError(f"{data_dir} is not a pose dataset (no normal/position labels): capture one with "
                           "binpick.collect.pose_captures.capture_pose_dataset")
    est = PoseEstimator.load(normal_dir, position_dir, threads=threads, tta=tta)
    sel = np.arange(len(labels)) if indices is None else np.asarray(indices, dtype=np.int64)
    patches = load_images(index, (est.patch_px, est.patch_px))[sel]
    t0 = time.perf_counter()
    normals, positions = est.predict_patches(patches)
    ms = 1e3 * (time.perf_counter() - t0) / max(len(sel), 1)
    ang, ang_base, err, err_base, depth, lateral = [], [], [], [], [], []
    for k, i in enumerate(sel):
        lb = labels[int(i)]
        T = np.asarray(lb["T_base_camera"], np.float64)
        e = estimate_pose(normals[k], positions[k], lb["box_px"], intrinsics_from_label(lb), T)
        n_true, p_true = np.asarray(lb["normal"]), np.asarray(lb["p_camera_m"])
        ang.append(normal_angle_deg(e.normal_camera, n_true)[0])
        ang_base.append(normal_angle_deg(e.normal_base, T[:3, :3] @ n_true)[0])
        d = 1e3 * (e.p_camera_m - p_true)
        err.append(np.linalg.norm(d))
        err_base.append(1e3 * np.linalg.norm(e.p_base_m - (T[:3, :3] @ p_true + T[:3, 3])))
        depth.append(abs(d[2]))
        lateral.append(np.hypot(d[0], d[1]))
    return {"n": len(sel), "normal": _stats(np.array(ang), normal_tolerance_deg, "deg"),
            "position": _stats(np.array(err), position_tolerance_mm, "mm"),
            "depth": _stats(np.array(depth), position_tolerance_mm, "mm"),
            "lateral": _stats(np.array(lateral), position_tolerance_mm, "mm"),
            "base_frame": {"normal_mean_deg": float(np.mean(ang_base)), "position_mean_mm": float(np.mean(err_base))},
            "ms_per_patch": ms}


def evaluate_occlusion_model(model_dir: Path, data_dir: Path, indices: Sequence[int] | np.ndarray | None = None,
                             threads: int = 1) -> dict[str, Any]:
    """Accuracy and confusion matrix (rows truth, columns prediction, order left/right/same) of the
    occlusion CNN on an occlusion dataset (:func:`binpick.collect.occlusion_captures.capture_occlusion_dataset`)."""
    index = read_index(Path(data_dir))
    if "occlusion" not in index.labels[0]:
        raise DatasetError(f"{data_dir} is not an occlusion dataset (no occlusion labels): capture one with "
                           "binpick.collect.occlusion_captures.capture_occlusion_dataset")
    pred = Predictor.load(Path(model_dir), threads=threads)
    sel = np.arange(len(index.labels)) if indices is None else np.asarray(indices, dtype=np.int64)
    size = pred.input_size or (32, 32)
    probs = pred(pred.prepare(list(load_images(index, size)[sel])))
    truth = np.array([OCCLUSION_LABELS.index(index.labels[int(i)]["occlusion"]) for i in sel])
    guess = probs.argmax(axis=1)
    confusion = np.zeros((3, 3), dtype=np.int64)
    np.add.at(confusion, (truth, guess), 1)
    return {"n": len(sel), "accuracy": float(np.mean(truth == guess)), "labels": list(OCCLUSION_LABELS),
            "confusion": confusion.tolist()}
