"""Train the Mask R-CNN of seed 003 §III-A on bin captures (``binpick bins capture``).

Why a loop of its own and not a :class:`~binpick.training.tasks.TaskSpec`: the
shared loop feeds fixed-size tensor batches to ``loss(model(x), y)`` and picks
the best epoch from reduced tensor outputs; Mask R-CNN takes a list of images
with per-image targets (a varying number of instances), computes its own loss
dict in training mode, and is judged by COCO AP on eval-mode detections. What
the two loops share is taken from :mod:`binpick.training.trainer`: the
checkpoint format (``torch.save`` of tensors and plain types, read back with
``weights_only=True``), resume rules (same config but ``threads``, same
dataset fingerprint), the rich progress display with the live loss, the
allocator and denormal settings, and model storage (safetensors +
``model.json``). There is no ONNX export (see :mod:`binpick.models.mask_rcnn`).

``MODEL_DIR`` after :func:`train_mask_rcnn`::

    model.safetensors, model.json   weights of the best epoch (validation mask AP) + how to rebuild
    checkpoint.pt                   state after the last finished epoch
    history.json                    per epoch: train_loss, val_loss, val AP numbers, lr, seconds, cpu_seconds
    train_config.json               MaskRCNNTrainConfig, dataset, split sizes, model kwargs
    metrics.json                    validation numbers of the best epoch, timings, stopping reason

Targets come from the captures' instance-id images
(:func:`binpick.perception.mask_ap.instances_from_ids`): one instance per part
with at least ``min_pixels`` visible pixels at the working size. Augmentation:
random horizontal and vertical flips (the overhead view has no up or down).
Batch order, flips and torchvision's RoI sampling are seeded by
``(seed, epoch)``, so a resumed run takes the same steps as an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from binpick import __version__
from binpick.atomic_io import write_json_atomic
from binpick.errors import ConfigError, UnknownNameError
from binpick.models.registry import build_model
from binpick.models.storage import save_model, state_dict_copy
from binpick.perception.mask_ap import MIN_PIXELS, InstanceTargets, coco_ap, predict_instances
from binpick.training.data import split_indices
from binpick.training.instance_captures import load_instance_captures
from binpick.training.trainer import (
    keep_freed_memory,
    load_resumable_checkpoint,
    progress_display,
    save_checkpoint,
)

__all__ = ["CHECKPOINT", "CHECKPOINT_FORMAT", "MaskRCNNTrainConfig", "lr_factor", "train_mask_rcnn"]

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_FORMAT = "binpick-mask-rcnn-checkpoint/1"
KIND = "mask_rcnn"
METRIC = "segm_ap"  # picks the best epoch: mask AP@[.5:.95] on the validation split
_RESUME_IGNORES = ("threads",)  # fields that do not change the result


@dataclass(frozen=True)
class MaskRCNNTrainConfig:
    """Hyper-parameters of a Mask R-CNN run, saved in ``train_config.json`` and the checkpoint.

    Attributes:
        epochs: passes over the training split.
        batch_size: images per optimiser step.
        optimizer: ``"adamw"`` or ``"sgd"`` (momentum; the paper's, with lr 0.02 for batch 16 on COCO
            and the ``"step"`` schedule).
        lr: learning rate after warm-up.
        momentum: SGD momentum (ignored by AdamW).
        weight_decay: L2 weight decay (the paper: 1e-4).
        warmup_steps: steps of linear warm-up from ``lr / 10`` (a from-scratch RPN diverges without).
        schedule: ``"step"`` (×0.1 at 2/3 and at 8/9 of the steps: the paper's 120k and 160k of
            180k iterations), ``"cosine"`` (to ``lr · min_lr_ratio``) or ``"constant"``.
        min_lr_ratio: floor of the cosine schedule, fraction of ``lr``.
        clip_grad_norm: gradients are clipped to this total norm (0 = no clipping).
        input_size: working ``(width, height)``: captures are resized to it at load, and the
            model's ``min_size`` / ``max_size`` are set to match.
        min_pixels: visible pixels an instance needs (at ``input_size``) to be a target.
        augment: random horizontal and vertical flips of training images (targets follow).
        val_fraction: share of the captures held out to pick the best epoch.
        backbone: ``"tiny"`` or ``"resnet18"`` (:class:`binpick.models.mask_rcnn.MaskRCNNSegmenter`).
        model_kwargs: further constructor kwargs of the model (anchor sizes, widths…).
        seed: split, initialisation, batch order, flips and RoI sampling derive from it.
        threads: torch CPU threads.
        max_samples: use only the first N captures (None = all).
    """

    epochs: int = 16
    batch_size: int = 2
    optimizer: Literal["adamw", "sgd"] = "adamw"
    lr: float = 2e-3
    momentum: float = 0.9
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    schedule: Literal["step", "cosine", "constant"] = "cosine"
    min_lr_ratio: float = 0.02
    clip_grad_norm: float = 10.0
    input_size: tuple[int, int] = (320, 256)
    min_pixels: int = MIN_PIXELS
    augment: bool = True
    val_fraction: float = 0.1
    backbone: str = "tiny"
    model_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    threads: int = 1
    max_samples: int | None = None

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "threads", "min_pixels"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
        if self.optimizer not in ("sgd", "adamw"):
            raise UnknownNameError("optimizer", str(self.optimizer), ("sgd", "adamw"))
        if self.schedule not in ("step", "cosine", "constant"):
            raise UnknownNameError("schedule", str(self.schedule), ("step", "cosine", "constant"))
        if not float(self.lr) > 0 or float(self.weight_decay) < 0 or float(self.clip_grad_norm) < 0:
            raise ConfigError(f"need lr > 0, weight_decay >= 0, clip_grad_norm >= 0; got {self.lr}, "
                              f"{self.weight_decay}, {self.clip_grad_norm}")
        if not 0.0 <= float(self.momentum) < 1.0 or not 0.0 <= float(self.min_lr_ratio) <= 1.0:
            raise ConfigError(f"momentum must be in [0, 1) and min_lr_ratio in [0, 1], got {self.momentum}, "
                              f"{self.min_lr_ratio}")
        if not isinstance(self.warmup_steps, int) or self.warmup_steps < 0:
            raise ConfigError(f"warmup_steps must be an integer >= 0, got {self.warmup_steps!r}")
        if not 0.0 < float(self.val_fraction) < 1.0:
            raise ConfigError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")
        if len(self.input_size) != 2 or min(int(s) for s in self.input_size) < 32:
            raise ConfigError(f"input_size must be (width, height) of at least 32 px, got {self.input_size!r}")
        object.__setattr__(self, "input_size", (int(self.input_size[0]), int(self.input_size[1])))
        reserved = {"num_classes", "backbone", "min_size", "max_size"} & set(self.model_kwargs)
        if reserved:
            raise ConfigError(f"model_kwargs may not set {sorted(reserved)}: they follow from the data, "
                              "backbone and input_size")
        if self.max_samples is not None and int(self.max_samples) < 2:
            raise ConfigError(f"max_samples must be >= 2 or None, got {self.max_samples!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (tuples become lists)."""
        return json_ready(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MaskRCNNTrainConfig:
        """Inverse of :meth:`to_dict`; unknown keys are a :class:`ConfigError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown Mask R-CNN training keys {unknown}; valid keys: {', '.join(sorted(names))}")
        return cls(**{k: tuple(v) if k == "input_size" else v for k, v in d.items()})


def json_ready(value: Any) -> Any:
    """Tuples → lists, recursively (what a JSON round trip gives, so configs compare equal after one)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def lr_factor(step: int, total_steps: int, config: MaskRCNNTrainConfig) -> float:
    """Multiplier of ``config.lr`` at optimiser step ``step`` (0-based) of ``total_steps``."""
    warm = 1.0
    if step < config.warmup_steps:
        warm = 0.1 + 0.9 * step / config.warmup_steps
    t = step / max(total_steps, 1)
    if config.schedule == "step":
        return warm * (0.01 if t >= 8 / 9 else 0.1 if t >= 2 / 3 else 1.0)
    if config.schedule == "cosine":
        floor = config.min_lr_ratio
        return warm * (floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * t)))
    return warm


def train_mask_rcnn(data_dir: Path, out_dir: Path, config: MaskRCNNTrainConfig | None = None,
                    progress: bool = True) -> dict[str, Any]:
    """Train (or resume training) a Mask R-CNN on the capture folder ``data_dir`` into ``out_dir``.

    Returns:
        The content of ``metrics.json``: ``best`` (validation AP numbers of the best epoch), ``best_epoch``,
        ``epochs_run``, ``stopped``, timings (``step_seconds``: mean wall time of a training step), sizes,
        ``params``.

    Raises:
        DatasetError: missing or unusable captures. ConfigError: ``out_dir`` holds another run.
    """
    config = config or MaskRCNNTrainConfig()
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    keep_freed_memory()
    torch.set_flush_denormal(True)  # as the shared trainer: subnormal gradients are slow on CPU
    try:
        return _Run(Path(data_dir), Path(out_dir), config, progress).execute()
    finally:
        torch.set_flush_denormal(False)
        torch.set_num_threads(prev_threads)


def _comparable(config: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in config.items() if k not in _RESUME_IGNORES}


def _target_tensors(target: InstanceTargets) -> dict[str, torch.Tensor]:
    """torchvision's target dict of one image."""
    return {"boxes": torch.from_numpy(target.boxes), "labels": torch.from_numpy(target.labels),
            "masks": torch.from_numpy(target.masks).to(torch.uint8)}


def _flip(image: torch.Tensor, target: dict[str, torch.Tensor], hflip: bool,
          vflip: bool) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """A ``(3, H, W)`` image and its targets flipped as asked; pixel-edge boxes follow exactly."""
    masks, boxes = target["masks"], target["boxes"].clone()
    h, w = image.shape[1:]
    if hflip:
        image, masks = image.flip(2), masks.flip(2)
        boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
    if vflip:
        image, masks = image.flip(1), masks.flip(1)
        boxes[:, [1, 3]] = h - boxes[:, [3, 1]]
    return image, {**target, "boxes": boxes, "masks": masks}


@dataclass
class _Run:
    data_dir: Path
    out: Path
    config: MaskRCNNTrainConfig
    progress: bool

    def execute(self) -> dict[str, Any]:
        cfg = self.config
        t_load = time.perf_counter()
        images, targets, manifest = load_instance_captures(self.data_dir, cfg.input_size, cfg.min_pixels,
                                                           cfg.max_samples)
        train_idx, val_idx = split_indices(len(images), cfg.val_fraction, cfg.seed)
        load_seconds = time.perf_counter() - t_load
        fingerprint = str(manifest.get("fingerprint", ""))
        n_classes = int(manifest.get("n_object_classes") or max(int(t.labels.max(initial=0)) for t in targets))
        model_kwargs = {**json_ready(cfg.model_kwargs), "num_classes": n_classes + 1, "backbone": cfg.backbone,
                        "min_size": min(cfg.input_size), "max_size": max(cfg.input_size)}
        torch.manual_seed(cfg.seed)
        model = build_model(KIND, **model_kwargs)
        opt = self._optimizer(model)
        steps_per_epoch = math.ceil(len(train_idx) / cfg.batch_size)
        total_steps = cfg.epochs * steps_per_epoch
        sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, total_steps, cfg))
        ckpt_path = self.out / CHECKPOINT
        state = self._fresh_state(fingerprint)
        if ckpt_path.is_file():
            state = self._resume(ckpt_path, fingerprint, model, opt, sched)
        self.out.mkdir(parents=True, exist_ok=True)
        input_shape = (3, cfg.input_size[1], cfg.input_size[0])
        write_json_atomic(self.out / "train_config.json", {
            "kind": KIND, "config": cfg.to_dict(), "model_kwargs": model.config, "dataset": str(self.data_dir),
            "dataset_fingerprint": fingerprint, "n_train": len(train_idx), "n_val": len(val_idx),
            "n_train_instances": int(sum(len(targets[i]) for i in train_idx)),
            "classes_by_part": manifest.get("classes_by_part", {}), "input_shape": list(input_shape),
            "binpick_version": __version__})

        with progress_display(self.progress) as show:
            while not state["finished"]:
                epoch = state["epoch"]
                t0, c0 = time.perf_counter(), time.process_time()
                lr = opt.param_groups[0]["lr"]
                train_loss, step_s = self._train_epoch(model, opt, sched, images, targets, train_idx, epoch, show)
                val = self._evaluate(model, images, targets, val_idx, n_classes, epoch)
                row = {"epoch": epoch + 1, "train_loss": train_loss, "val_loss": val.pop("loss"),
                       **{f"val_{k}": v for k, v in val.items()}, "lr": lr, "step_seconds": step_s,
                       "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0}
                self._end_epoch(state, row, model)
                save_checkpoint(ckpt_path, {**state, "model": model.state_dict(), "optimizer": opt.state_dict(),
                                             "scheduler": sched.state_dict()})
                write_json_atomic(self.out / "history.json", state["history"])
                show.epoch_done(row, METRIC, cfg.epochs)

        model.load_state_dict(state["best_state"])
        save_model(model.eval(), self.out, input_shape)
        history = state["history"]
        best_row = history[state["best_epoch"] - 1]
        metrics = {
            "kind": KIND, "metric": f"val_{METRIC}", "higher_is_better": True, "best_epoch": state["best_epoch"],
            "best": {k: v for k, v in best_row.items() if k.startswith("val_")},
            "epochs_run": len(history), "stopped": state["stopped"],
            "train_seconds": float(sum(r["seconds"] for r in history)),
            "train_cpu_seconds": float(sum(r["cpu_seconds"] for r in history)),
            "step_seconds": float(np.mean([r["step_seconds"] for r in history])),
            "load_seconds": load_seconds, "n_train": len(train_idx), "n_val": len(val_idx),
            "params": int(sum(p.numel() for p in model.parameters())), "input_shape": list(input_shape),
            "threads": cfg.threads,
        }
        write_json_atomic(self.out / "metrics.json", metrics)
        return metrics

    # ------------------------------------------------------------------ pieces

    def _optimizer(self, model: torch.nn.Module) -> torch.optim.Optimizer:
        cfg = self.config
        params = [p for p in model.parameters() if p.requires_grad]
        if cfg.optimizer == "adamw":
            return torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
        return torch.optim.SGD(params, lr=cfg.lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay)

    def _fresh_state(self, fingerprint: str) -> dict[str, Any]:
        return {"format": CHECKPOINT_FORMAT, "kind": KIND, "config": self.config.to_dict(),
                "dataset_fingerprint": fingerprint, "epoch": 0, "history": [], "best_metric": None,
                "best_epoch": 0, "best_state": {}, "finished": False, "stopped": ""}

    def _resume(self, path: Path, fingerprint: str, model, opt, sched) -> dict[str, Any]:
        ckpt = load_resumable_checkpoint(path, lambda c: c.get("format") == CHECKPOINT_FORMAT,
                                         "a Mask R-CNN checkpoint", _comparable(self.config.to_dict()), fingerprint,
                                         _comparable)
        model.load_state_dict(ckpt.pop("model"))
        opt.load_state_dict(ckpt.pop("optimizer"))
        sched.load_state_dict(ckpt.pop("scheduler"))
        ckpt["config"] = self.config.to_dict()
        return ckpt

    def _epoch_seed(self, epoch: int, part: int) -> int:
        return self.config.seed * 100_003 + epoch * 7 + part

    def _train_epoch(self, model, opt, sched, images: np.ndarray, targets: list[InstanceTargets],
                     idx: np.ndarray, epoch: int, show) -> tuple[float, float]:
        cfg = self.config
        model.train()
        gen = torch.Generator().manual_seed(self._epoch_seed(epoch, 0))
        torch.manual_seed(self._epoch_seed(epoch, 1))  # torchvision samples RPN anchors and RoIs from it
        order = idx[torch.randperm(len(idx), generator=gen).numpy()]
        batches = [order[k:k + cfg.batch_size] for k in range(0, len(order), cfg.batch_size)]
        show.start_epoch(epoch + 1, cfg.epochs, len(batches))
        total, count, step_time = 0.0, 0, 0.0
        for rows in batches:
            flips = (torch.rand(len(rows), 2, generator=gen) < 0.5) & cfg.augment  # drawn either way: same order
            t0 = time.perf_counter()
            xs, ys = [], []
            for i, (h, v) in zip(rows, flips.tolist()):
                x, y = _flip(self._image(images, i), _target_tensors(targets[i]), h, v)
                xs.append(x)
                ys.append(y)
            loss = sum(model(xs, ys).values())
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.clip_grad_norm:
                torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.clip_grad_norm)
            opt.step()
            sched.step()
            step_time += time.perf_counter() - t0
            total += float(loss.detach()) * len(rows)
            count += len(rows)
            show.batch_done(total / count)
        return total / count, step_time / len(batches)

    @staticmethod
    def _image(images: np.ndarray, i: int) -> torch.Tensor:
        return torch.from_numpy(images[i]).permute(2, 0, 1).float().div_(255.0)

    @torch.no_grad()
    def _evaluate(self, model, images: np.ndarray, targets: list[InstanceTargets], idx: np.ndarray,
                  n_classes: int, epoch: int) -> dict[str, float]:
        # the loss dict exists only in training mode: BatchNorm is held in eval mode (running statistics
        # untouched), and the RPN and RoI sampling draw from a seeded global generator, restored afterwards
        model.train()
        for m in model.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.eval()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self._epoch_seed(epoch, 2))
            losses = [float(sum(model([self._image(images, i)], [_target_tensors(targets[i])]).values()))
                      for i in idx]
        predictions = [predict_instances(model, images[i], score_threshold=0.0) for i in idx]
        model.train()
        return {"loss": float(np.mean(losses)), **coco_ap([targets[i] for i in idx], predictions, n_classes)}

    def _end_epoch(self, state: dict[str, Any], row: dict[str, Any], model) -> None:
        value = row[f"val_{METRIC}"]
        value = -1.0 if math.isnan(value) else value  # no validation instances: every epoch ties
        state["history"].append(row)
        state["epoch"] += 1
        if state["best_metric"] is None or value > state["best_metric"]:
            state.update(best_metric=value, best_epoch=state["epoch"], best_state=state_dict_copy(model))
        if state["epoch"] >= self.config.epochs:
            state.update(finished=True, stopped=f"finished {self.config.epochs} epochs")
