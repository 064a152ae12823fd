"""The one training loop every model kind shares (Adam, validation, schedule, early stopping, resume).

``MODEL_DIR`` after :func:`train_model`::

    model.safetensors, model.json   best weights + how to rebuild (binpick.models.storage)
    model.onnx                      the same network for onnxruntime (Predictor)
    checkpoint.pt                   state after the last finished epoch (tensors and plain types only)
    history.json                    per epoch: train_loss, val_loss, val metrics, lr, seconds, cpu_seconds
    train_config.json               kind, TrainConfig, dataset, split sizes, data-derived constants
    metrics.json                    validation metrics of the best epoch, timings, stopping reason

Resume: rerunning with the same kind, dataset and config continues after the
last epoch saved in ``checkpoint.pt`` (written atomically at the end of each
epoch and read with ``torch.load(weights_only=True)``, so no pickle is run).
Batch order and flips are seeded by ``(seed, epoch)``, so a resumed run takes
the same steps as an uninterrupted one.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic
from binpick.errors import ConfigError
from binpick.models.onnx_export import ONNX_FILE, export_onnx
from binpick.models.registry import build_model
from binpick.models.storage import save_model, state_dict_copy
from binpick.training.config import TrainConfig
from binpick.training.data import read_index, split_indices
from binpick.training.tasks import TaskData, TaskSpec, get_task

__all__ = ["CHECKPOINT", "CHECKPOINT_FORMAT", "keep_freed_memory", "load_checkpoint", "load_resumable_checkpoint",
           "progress_display", "save_checkpoint", "train_model"]

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_FORMAT = "binpick-train-checkpoint/1"
_RESUME_IGNORES = ("threads",)  # fields that do not change the result


def keep_freed_memory() -> None:
    """Ask glibc to keep freed blocks instead of returning them to the OS.

    The CPU allocator of PyTorch does not cache: every batch frees and re-allocates
    activations of megabytes, which glibc serves with fresh ``mmap`` pages, so the
    kernel zero-fills them again (a third of the training time went to page faults).
    Raising the mmap and trim thresholds makes these blocks reusable; the process
    keeps its peak memory. Harmless where glibc is absent.
    """
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD: blocks below 1 GiB come from the heap
        libc.mallopt(-1, 1 << 30)  # M_TRIM_THRESHOLD: keep up to 1 GiB of free heap
    except (OSError, AttributeError):
        pass


def train_model(kind: str, data_dir: Path, out_dir: Path, config: TrainConfig, progress: bool = True) -> dict:
    """Train (or resume training) model ``kind`` on the dataset ``data_dir`` into ``out_dir``.

    Args:
        kind: ``"locator"`` or ``"segmenter"`` (see :data:`binpick.training.tasks.TASKS`).
        data_dir: a ``binpick synth`` dataset folder.
        out_dir: model folder (created; resumed when it holds a checkpoint of the same run).
        config: hyper-parameters (e.g. :func:`binpick.training.default_train_config`).
        progress: show a rich progress bar with live loss and metric on stderr.

    Returns:
        The content of ``metrics.json``: ``best`` (validation metrics of the best epoch),
        ``best_epoch``, ``epochs_run``, ``stopped``, ``train_seconds``, sizes and params.

    Raises:
        DatasetError: missing or unusable dataset. ConfigError: ``out_dir`` holds another run.
    """
    spec = get_task(kind)
    out = Path(out_dir)
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    keep_freed_memory()
    # Flush denormals to zero: once trained, the U-Net's gradients on the dark bin images are full of
    # subnormal floats, which the CPU handles in microcode: an epoch became 14× slower without this.
    torch.set_flush_denormal(True)
    try:
        return _Run(spec, Path(data_dir), out, config, progress).execute()
    finally:
        torch.set_flush_denormal(False)
        torch.set_num_threads(prev_threads)


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Read a checkpoint with ``weights_only=True`` (tensors and plain Python types only)."""
    return torch.load(Path(path), map_location="cpu", weights_only=True)


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    buf = io.BytesIO()
    torch.save(state, buf)
    write_bytes_atomic(path, buf.getvalue())


def load_resumable_checkpoint(path: Path, is_kind: Callable[[dict[str, Any]], bool], kind: str,
                              config: dict[str, Any], fingerprint: str,
                              comparable: Callable[[dict[str, Any]], dict[str, Any]]) -> dict[str, Any]:
    """The checkpoint at ``path`` if a run of ``config`` on the dataset ``fingerprint`` may resume from it.

    Args:
        is_kind: whether the loaded checkpoint is of the expected format and model (``kind`` names it).
        config: the run's comparable settings; ``comparable`` turns the checkpoint's into the same form.

    Raises:
        ConfigError: unreadable, another kind, other settings (named), or another dataset; each message
            says to use a new folder or delete the file.
    """
    try:
        ckpt = load_checkpoint(path)
    except Exception as e:  # noqa: BLE001 — a damaged file (many error types): say which and how to start over
        raise ConfigError(f"{path} is unreadable ({type(e).__name__}): delete it to train from scratch") from None
    fix = f"use a new output folder or delete {path} to train from scratch"
    if not is_kind(ckpt):
        raise ConfigError(f"{path} is not {kind} ({ckpt.get('kind')!r}): {fix}")
    old = comparable(ckpt["config"])
    diff = sorted(k for k in set(old) | set(config) if old.get(k) != config.get(k))
    if diff:
        raise ConfigError(f"{path} was trained with other settings ({', '.join(diff)}): {fix}")
    if ckpt.get("dataset_fingerprint") != fingerprint:
        raise ConfigError(f"{path} was trained on another dataset: {fix}")
    return ckpt


def _comparable(config: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in config.items() if k not in _RESUME_IGNORES}


@dataclass
class _Run:
    spec: TaskSpec
    data_dir: Path
    out: Path
    config: TrainConfig
    progress: bool

    def execute(self) -> dict:
        cfg, spec = self.config, self.spec
        t_load = time.perf_counter()
        index = read_index(self.data_dir, cfg.max_samples)
        train_idx, val_idx = split_indices(len(index.labels), cfg.val_fraction, cfg.seed)
        data = spec.load(index, cfg, train_idx)
        load_seconds = time.perf_counter() - t_load
        fingerprint = str(index.manifest.get("fingerprint", ""))
        torch.manual_seed(cfg.seed)
        # channels-last (NHWC) convolutions are 2–3× faster on CPU for these few-channel networks
        model = build_model(spec.model_name, **spec.model_kwargs(data, cfg)).to(memory_format=torch.channels_last)
        multiple = int(getattr(model, "multiple", 1) or 1)
        if cfg.input_size[0] % multiple or cfg.input_size[1] % multiple:
            w, h = (-(-s // multiple) * multiple for s in cfg.input_size)
            raise ConfigError(f"input_size {cfg.input_size[0]},{cfg.input_size[1]} must be multiples of {multiple} "
                              f"for this {spec.model_name} (its downsampling levels); e.g. input_size={w},{h}",
                              setting=("input_size", f"{w},{h}"), scope="training")
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        sched = self._scheduler(opt)
        loss_fn = spec.make_loss(data)
        ckpt_path = self.out / CHECKPOINT
        state = self._fresh_state(fingerprint)
        if ckpt_path.is_file():
            state = self._resume(ckpt_path, fingerprint, model, opt, sched)
        self.out.mkdir(parents=True, exist_ok=True)
        input_shape = (3, cfg.input_size[1], cfg.input_size[0])
        write_json_atomic(self.out / "train_config.json", {
            "kind": spec.kind, "model": spec.model_name, "config": cfg.to_dict(), "dataset": str(self.data_dir),
            "dataset_fingerprint": fingerprint, "n_train": len(train_idx), "n_val": len(val_idx),
            "input_shape": list(input_shape), "extras": data.extras, "binpick_version": __version__})

        with progress_display(self.progress) as show:
            while not state["finished"]:
                epoch = state["epoch"]  # 0-based index of the epoch about to run
                t0, c0 = time.perf_counter(), time.process_time()
                lr = opt.param_groups[0]["lr"]
                train_loss = self._train_epoch(model, opt, loss_fn, data, train_idx, epoch, show)
                val = self._evaluate(model, loss_fn, data, val_idx)
                row = {"epoch": epoch + 1, "train_loss": train_loss, "val_loss": val.pop("loss"),
                       **{f"val_{k}": v for k, v in val.items()}, "lr": lr,
                       "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0}
                self._end_epoch(state, row, model, sched)
                save_checkpoint(ckpt_path, {**state, "model": model.state_dict(), "optimizer": opt.state_dict(),
                                             "scheduler": sched.state_dict() if sched is not None else {}})
                write_json_atomic(self.out / "history.json", state["history"])
                show.epoch_done(row, spec.metric, cfg.epochs)

        model.load_state_dict(state["best_state"])
        model.eval()
        save_model(model, self.out, input_shape)
        export_onnx(model, self.out / ONNX_FILE, input_shape)
        best_row = state["history"][state["best_epoch"] - 1]
        metrics = {
            "kind": spec.kind, "model": spec.model_name, "metric": f"val_{spec.metric}",
            "higher_is_better": spec.higher_is_better, "best_epoch": state["best_epoch"],
            "best": {k: v for k, v in best_row.items() if k.startswith("val_")},
            "epochs_run": len(state["history"]), "stopped": state["stopped"],
            "train_seconds": float(sum(r["seconds"] for r in state["history"])),
            # CPU time of all threads: on a shared machine, wall time also counts other processes
            "train_cpu_seconds": float(sum(r.get("cpu_seconds", 0.0) for r in state["history"])),
            "load_seconds": load_seconds,
            "n_train": len(train_idx), "n_val": len(val_idx),
            "params": int(sum(p.numel() for p in model.parameters())), "input_shape": list(input_shape),
            "threads": cfg.threads, "extras": data.extras,
        }
        write_json_atomic(self.out / "metrics.json", metrics)
        return metrics

    # ------------------------------------------------------------------ pieces

    def _scheduler(self, opt: torch.optim.Optimizer):
        cfg = self.config
        if cfg.schedule == "cosine":
            return torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.epochs, eta_min=cfg.lr * cfg.min_lr_ratio)
        if cfg.schedule == "plateau":
            return torch.optim.lr_scheduler.ReduceLROnPlateau(
                opt, mode="max" if self.spec.higher_is_better else "min", factor=0.5,
                patience=max(1, self.config.patience // 3) if self.config.patience else 3)
        return None

    def _fresh_state(self, fingerprint: str) -> dict[str, Any]:
        return {"format": CHECKPOINT_FORMAT, "kind": self.spec.kind, "config": self.config.to_dict(),
                "dataset_fingerprint": fingerprint, "epoch": 0, "history": [], "best_metric": None,
                "best_epoch": 0, "best_state": {}, "bad_epochs": 0, "finished": False, "stopped": ""}

    def _resume(self, path: Path, fingerprint: str, model, opt, sched) -> dict[str, Any]:
        ckpt = load_resumable_checkpoint(path, lambda c: c.get("format") == CHECKPOINT_FORMAT and
                                         c.get("kind") == self.spec.kind, f"a {self.spec.kind} checkpoint",
                                         _comparable(self.config.to_dict()), fingerprint, _comparable)
        model.load_state_dict(ckpt.pop("model"))
        opt.load_state_dict(ckpt.pop("optimizer"))
        sched_state = ckpt.pop("scheduler")
        if sched is not None and sched_state:
            sched.load_state_dict(sched_state)
        ckpt["config"] = self.config.to_dict()
        return ckpt

    def _batches(self, idx: np.ndarray, epoch: int | None) -> Iterator[tuple[np.ndarray, torch.Generator | None]]:
        """Index batches: shuffled by ``(seed, epoch)`` for training, in order for validation (epoch None)."""
        bs = self.config.batch_size
        if epoch is None:
            for k in range(0, len(idx), bs):
                yield idx[k:k + bs], None
            return
        gen = torch.Generator().manual_seed(self.config.seed * 100_003 + epoch)
        order = idx[torch.randperm(len(idx), generator=gen).numpy()]
        for k in range(0, len(order), bs):
            yield np.sort(order[k:k + bs]), gen  # sorted rows read memory in order; the batch is the same set

    def _tensors(self, data: TaskData, rows: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        # NHWC uint8 → NCHW view with channels-last strides (no copy of the layout); §3.2: scale to [0, 1]
        x = torch.from_numpy(data.images[rows]).permute(0, 3, 1, 2).float().div_(255.0)
        return x.contiguous(memory_format=torch.channels_last), self.spec.target_tensor(data.targets[rows])

    def _train_epoch(self, model, opt, loss_fn, data: TaskData, idx: np.ndarray, epoch: int, show) -> float:
        model.train()
        total, count = 0.0, 0
        n_batches = math.ceil(len(idx) / self.config.batch_size)
        show.start_epoch(epoch + 1, self.config.epochs, n_batches)
        for rows, gen in self._batches(idx, epoch):
            x, y = self._tensors(data, rows)
            if self.config.augment and self.spec.flip is not None:
                flips = torch.rand(2, len(rows), generator=gen) < 0.5
                x, y = self.spec.flip(x, y, flips[0], flips[1])
            if self.config.augment and self.spec.photometric is not None:
                x = self.spec.photometric(x, gen, self.config)
            if self.config.augment and self.spec.augment_batch is not None:
                x, y = self.spec.augment_batch(x, y, gen)
            x = x.contiguous(memory_format=torch.channels_last)
            loss = loss_fn(model(x), y)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(rows)
            count += len(rows)
            show.batch_done(total / count)
        return total / count

    @torch.no_grad()
    def _evaluate(self, model, loss_fn, data: TaskData, idx: np.ndarray) -> dict[str, float]:
        model.eval()
        outs, targets, total = [], [], 0.0
        for rows, _ in self._batches(idx, None):
            x, y = self._tensors(data, rows)
            out = model(x)
            total += float(loss_fn(out, y)) * len(rows)
            outs.append(self.spec.reduce_output(out))
            targets.append(y)
        metrics = self.spec.metrics(torch.cat(outs), torch.cat(targets), self.config)
        return {"loss": total / len(idx), **metrics}

    def _end_epoch(self, state: dict[str, Any], row: dict[str, Any], model, sched) -> None:
        spec, cfg = self.spec, self.config
        value = row[f"val_{spec.metric}"]
        best = state["best_metric"]
        better = best is None or (value > best if spec.higher_is_better else value < best)
        state["history"].append(row)
        state["epoch"] += 1
        if better:
            state.update(best_metric=value, best_epoch=state["epoch"], best_state=state_dict_copy(model), bad_epochs=0)
        else:
            state["bad_epochs"] += 1
        if isinstance(sched, torch.optim.lr_scheduler.ReduceLROnPlateau):
            sched.step(value)
        elif sched is not None:
            sched.step()
        if cfg.patience and state["bad_epochs"] >= cfg.patience:
            state.update(finished=True, stopped=f"early stop: no better val_{spec.metric} for {cfg.patience} epochs")
        elif state["epoch"] >= cfg.epochs:
            state.update(finished=True, stopped=f"finished {cfg.epochs} epochs")


class _Silent:
    def start_epoch(self, epoch: int, epochs: int, n_batches: int) -> None: ...
    def batch_done(self, loss: float) -> None: ...
    def epoch_done(self, row: dict[str, Any], metric: str, epochs: int) -> None: ...


class _RichDisplay(_Silent):
    """One bar per epoch with the running train loss; a line per finished epoch with the val metric."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("loss {task.fields[loss]}"), TextColumn("{task.fields[last]}"),
                            TimeElapsedColumn(), console=Console(stderr=True), transient=True)
        self.task = None
        self.last = ""

    def start_epoch(self, epoch: int, epochs: int, n_batches: int) -> None:
        if self.task is not None:
            self.bar.remove_task(self.task)
        self.task = self.bar.add_task(f"epoch {epoch}/{epochs}", total=n_batches, loss="…", last=self.last)

    def batch_done(self, loss: float) -> None:
        self.bar.update(self.task, advance=1, loss=f"{loss:.4g}")

    def epoch_done(self, row: dict[str, Any], metric: str, epochs: int) -> None:
        self.last = f"val {metric} {row[f'val_{metric}']:.4g}"
        self.bar.console.print(f"epoch {row['epoch']}/{epochs}: train loss {row['train_loss']:.4g}, "
                               f"val loss {row['val_loss']:.4g}, val {metric} {row[f'val_{metric}']:.4g}, "
                               f"lr {row['lr']:.3g}, {row['seconds']:.1f} s")


@contextmanager
def progress_display(enabled: bool):
    if not enabled:
        yield _Silent()
        return
    display = _RichDisplay()
    with display.bar:
        yield display
