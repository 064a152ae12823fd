"""The training pieces of seed 001's CNNs: data, losses, metrics and the label-preserving augmentations.

:mod:`binpick.training.tasks` wraps them into the ``normal``, ``position`` and
``occlusion`` :class:`~binpick.training.tasks.TaskSpec` entries; the shared loop
does the rest. Datasets come from :mod:`binpick.collect.pose_captures`.

Targets (first axis: samples)
-----------------------------
* ``normal``: ``(N, 3)`` the part normal (eq 4.6) turned into the box's ray frame
  (:func:`binpick.perception.pose_estimate.box_ray_rotation`: the patch cannot show
  how far off-axis it was cut; the estimate turns the prediction back).
* ``position``: ``(N, 16)``: columns 0–2 the network's target
  ``(k_d m·px, x_bo / w, y_bo / h)`` (:mod:`binpick.perception.pose_estimate`
  says why the box-frame pixel is divided by the box size), then what the
  millimetre metric needs: the box ``(x, y, w, h)`` px, ``fx, fy, cx, cy`` px
  and the 5 distortion coefficients. The loss and the augmentation read only
  columns 0–2.
* ``occlusion``: ``(N,)`` int64 index into
  :data:`~binpick.perception.occlusion_pairs.OCCLUSION_LABELS` (left, right, same).

Augmentation (thesis §4.2.1: 8-fold by 90° rotations and flips; §4.3: 4-fold)
------------------------------------------------------------------------------
Each training sample gets one symmetry drawn uniformly from
:data:`binpick.perception.pose_symmetries.SYMMETRIES` (or
``OCCLUSION_SYMMETRIES``), the patch is transformed by it and its label by the
same rule as :func:`~binpick.perception.pose_symmetries.transform_normal`,
:func:`~binpick.perception.pose_symmetries.transform_position` (with the box
side 1: the targets are box fractions) and
:func:`~binpick.perception.pose_symmetries.transform_occlusion_label` — batched
here, equal to them sample by sample (tested).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from binpick.errors import ConfigError, DatasetError
from binpick.perception.occlusion_pairs import OCCLUSION_LABELS
from binpick.perception.pose_labels import position_from_coefficients
from binpick.perception.pose_symmetries import OCCLUSION_SYMMETRIES, SYMMETRIES, PatchSymmetry, symmetry_matrix
from binpick.training.config import TrainConfig
from binpick.training.data import DatasetIndex, load_images

__all__ = [
    "POSITION_TARGET_COLUMNS",
    "apply_symmetries",
    "augment_normal_batch",
    "augment_occlusion_batch",
    "augment_position_batch",
    "load_normal",
    "load_occlusion",
    "load_position",
    "normal_kwargs",
    "normal_metrics",
    "occlusion_kwargs",
    "occlusion_metrics",
    "position_kwargs",
    "position_loss",
    "position_metrics",
]

POSITION_TARGET_COLUMNS = 16
_S = np.diag([1, -1])
_FIX = "capture one with binpick.collect.pose_captures.capture_pose_dataset"


# ----------------------------------------------------------------------------- data


def _square_input(config: TrainConfig) -> int:
    w, h = config.input_size
    if w != h:
        raise ConfigError(f"the pose and occlusion CNNs take square patches; input_size is {w}x{h}: make it "
                          f"square (input_size={w},{w})", setting=("input_size", f"{w},{w}"), scope="training")
    return w


def _pose_labels(index: DatasetIndex, fields: tuple[str, ...]) -> list[dict[str, Any]]:
    labels = list(index.labels)
    missing = [f for f in fields if f not in labels[0]]
    if missing:
        raise DatasetError(f"{index.root} has no {', '.join(missing)} labels, so it is not a pose dataset: {_FIX}")
    return labels


def load_normal(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``(images (N, S, S, 3) uint8, normals in the box ray frame (N, 3) float32, extras)`` of a pose dataset."""
    from binpick.perception.pose_estimate import box_ray_rotation, intrinsics_from_label

    s = _square_input(config)
    labels = _pose_labels(index, ("normal", "box_px", "intrinsics"))
    normals = [box_ray_rotation(lb["box_px"], intrinsics_from_label(lb)).T @ np.asarray(lb["normal"], np.float64)
               for lb in labels]
    return load_images(index, (s, s)), np.asarray(normals, np.float32), {"frame": "box ray frame"}


def load_position(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``(images, targets (N, 16) float32, extras)``; extras: the training split's mean and spread of the
    three network targets (``out_offset``, ``out_scale``: the model's fixed output affine, see PoseCNN)."""
    s = _square_input(config)
    labels = _pose_labels(index, ("position", "box_px", "intrinsics"))
    rows = []
    for lb in labels:
        x, y, w, h = lb["box_px"]
        k_d, x_bo, y_bo = lb["position"]
        d = lb["intrinsics"]
        rows.append([k_d, x_bo / w, y_bo / h, x, y, w, h, d["fx"], d["fy"], d["cx"], d["cy"], *d["dist"]])
    targets = np.asarray(rows, np.float64)
    head = targets[np.asarray(train_idx, np.int64), :3]
    extras = {"out_offset": head.mean(axis=0).tolist(), "out_scale": np.maximum(head.std(axis=0), 1e-6).tolist(),
              "target": ["k_d_m_px", "x_bo_over_w", "y_bo_over_h"]}
    return load_images(index, (s, s)), targets.astype(np.float32), extras


def load_occlusion(index: DatasetIndex, config: TrainConfig, train_idx: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``(images (N, S, S, 3) uint8, classes (N,) int64, extras)`` of an occlusion dataset."""
    s = _square_input(config)
    labels = list(index.labels)
    if "occlusion" not in labels[0]:
        raise DatasetError(f"{index.root} has no occlusion labels, so it is not an occlusion dataset: capture one "
                           "with binpick.collect.occlusion_captures.capture_occlusion_dataset")
    classes = np.asarray([OCCLUSION_LABELS.index(lb["occlusion"]) for lb in labels], np.int64)
    counts = np.bincount(classes[np.asarray(train_idx, np.int64)], minlength=len(OCCLUSION_LABELS))
    return load_images(index, (s, s)), classes, {"labels": list(OCCLUSION_LABELS),
                                                 "train_class_counts": counts.tolist()}


def normal_kwargs(extras: dict[str, Any], config: TrainConfig) -> dict[str, Any]:
    return {"input_size": _square_input(config)}


def position_kwargs(extras: dict[str, Any], config: TrainConfig) -> dict[str, Any]:
    return {"input_size": _square_input(config), "out_offset": list(extras["out_offset"]),
            "out_scale": list(extras["out_scale"])}


def occlusion_kwargs(extras: dict[str, Any], config: TrainConfig) -> dict[str, Any]:
    return {"input_size": _square_input(config), "n_classes": len(OCCLUSION_LABELS)}


def position_loss(scale: list[float]):
    """MSE (eq 2.6) of the position targets in units of their training spread:
    ``mean(((out - y[:, :3]) / scale)²)`` (the model's output affine undone, so k_d in m·px and the
    box fractions weigh alike)."""
    s = torch.tensor(scale, dtype=torch.float32)

    def loss(out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return (((out - y[:, :3]) / s) ** 2).mean()

    return loss


# ----------------------------------------------------------------------------- metrics


def _angles_deg(pred: torch.Tensor, target: torch.Tensor) -> np.ndarray:
    p = F.normalize(pred.double(), dim=1, eps=1e-12)
    t = F.normalize(target.double(), dim=1, eps=1e-12)
    return torch.rad2deg(torch.acos((p * t).sum(1).clamp(-1.0, 1.0))).numpy()


def normal_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """``angle_deg``: mean angle (degrees) between the normalised prediction and the true normal; its median;
    ``within_7deg``: share inside the grip tolerance (thesis §3: ±7°); ``mse`` of the raw outputs."""
    a = _angles_deg(pred, target)
    return {"angle_deg": float(a.mean()), "median_angle_deg": float(np.median(a)),
            "within_7deg": float(np.mean(a <= 7.0)), "mse": float(((pred - target) ** 2).mean())}


def _positions_mm(out: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from binpick.geometry.camera import CameraIntrinsics

    pred, true = [], []
    for o, t in zip(out, target):
        box = t[3:7]
        intr = CameraIntrinsics(1, 1, t[7], t[8], t[9], t[10], tuple(t[11:16]))  # size unused here
        for rows, c in ((pred, o), (true, t)):
            coeff = np.array([max(float(c[0]), 1e-3 * box[2]), c[1] * box[2], c[2] * box[3]])
            rows.append(position_from_coefficients(coeff, intr, box))
    return 1e3 * np.asarray(pred), 1e3 * np.asarray(true)


def position_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """Errors of the part origin the coefficients give (eq 4.14–4.17, distortion removed), millimetres.

    ``position_mm``: mean 3-D error; ``median_position_mm``; ``depth_mm``: mean |Δz|; ``lateral_mm``:
    mean error across the optical axis; ``within_6mm`` (thesis §3: ±6 mm); ``kd_mae`` (m·px) and
    ``xy_mae_box``: mean absolute error of the raw targets.
    """
    o, t = pred.double().numpy(), target.double().numpy()
    p, q = _positions_mm(o, t)
    d = p - q
    e = np.linalg.norm(d, axis=1)
    return {"position_mm": float(e.mean()), "median_position_mm": float(np.median(e)),
            "depth_mm": float(np.abs(d[:, 2]).mean()), "lateral_mm": float(np.hypot(d[:, 0], d[:, 1]).mean()),
            "within_6mm": float(np.mean(e <= 6.0)), "kd_mae": float(np.abs(o[:, 0] - t[:, 0]).mean()),
            "xy_mae_box": float(np.abs(o[:, 1:3] - t[:, 1:3]).mean())}


def occlusion_metrics(pred: torch.Tensor, target: torch.Tensor, config: TrainConfig) -> dict[str, float]:
    """``accuracy`` of the predicted classes and the recall of each (``recall_left`` …; 1 when absent)."""
    p, t = pred.long(), target.long()
    out = {"accuracy": float((p == t).double().mean())}
    for k, name in enumerate(OCCLUSION_LABELS):
        n = int((t == k).sum())
        out[f"recall_{name}"] = float(((p == k) & (t == k)).sum()) / n if n else 1.0
    return out


# ----------------------------------------------------------------------------- augmentation


def _apply_image(g: PatchSymmetry, x: torch.Tensor) -> torch.Tensor:
    """``(B, C, H, W)`` batch transformed like ``apply_to_patch(g, ·)`` does an ``(H, W, C)`` patch."""
    if g.hflip:
        x = x.flip(3)
    return torch.rot90(x, g.quarter_turns, dims=(2, 3)) if g.quarter_turns else x


def apply_symmetries(x: torch.Tensor, which: torch.Tensor, symmetries: tuple[PatchSymmetry, ...]) -> torch.Tensor:
    """Sample ``i`` of ``x`` ``(B, C, S, S)`` transformed by ``symmetries[which[i]]``."""
    if x.shape[-1] != x.shape[-2]:
        raise ConfigError(f"symmetry augmentation needs square patches, got {tuple(x.shape[-2:])}")
    out = x.clone()
    for k, g in enumerate(symmetries):
        sel = which == k
        if bool(sel.any()):
            out[sel] = _apply_image(g, x[sel])
    return out


def _draw(n: int, choices: int, gen: torch.Generator | None) -> torch.Tensor:
    return torch.randint(choices, (n,), generator=gen)


def augment_normal_batch(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator | None
                         ) -> tuple[torch.Tensor, torch.Tensor]:
    """8-fold augmentation of a normal batch: patches by a drawn symmetry, normals by ``diag(A, 1)``."""
    which = _draw(len(x), len(SYMMETRIES), gen)
    A = torch.tensor(np.stack([symmetry_matrix(g) for g in SYMMETRIES]), dtype=y.dtype)[which]  # (B, 2, 2)
    y = y.clone()
    y[:, :2] = torch.einsum("bij,bj->bi", A, y[:, :2])
    return apply_symmetries(x, which, SYMMETRIES), y


def augment_position_batch(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator | None
                           ) -> tuple[torch.Tensor, torch.Tensor]:
    """8-fold augmentation of a position batch: ``k_d`` kept, the box fractions about the box centre by
    ``S A S`` (``transform_position`` with box side 1); the geometry columns are left alone."""
    which = _draw(len(x), len(SYMMETRIES), gen)
    M = torch.tensor(np.stack([_S @ symmetry_matrix(g) @ _S for g in SYMMETRIES]), dtype=y.dtype)[which]
    y = y.clone()
    y[:, 1:3] = torch.einsum("bij,bj->bi", M, y[:, 1:3] - 0.5) + 0.5
    return apply_symmetries(x, which, SYMMETRIES), y


def augment_occlusion_batch(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator | None
                            ) -> tuple[torch.Tensor, torch.Tensor]:
    """4-fold augmentation of an occlusion batch (identity, 180°, upside-down, both); "left" ↔ "right"
    where the symmetry moves the left object to the right (``A[0, 0] = -1``)."""
    which = _draw(len(x), len(OCCLUSION_SYMMETRIES), gen)
    swaps = torch.tensor([symmetry_matrix(g)[0, 0] == -1 for g in OCCLUSION_SYMMETRIES])[which]
    left, right = OCCLUSION_LABELS.index("left"), OCCLUSION_LABELS.index("right")
    y2 = y.clone()
    y2[swaps & (y == left)] = right
    y2[swaps & (y == right)] = left
    return apply_symmetries(x, which, OCCLUSION_SYMMETRIES), y2
