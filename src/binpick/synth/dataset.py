"""Write a cut-and-paste dataset to disk: prepare, render in parallel, resume, merge.

Layout of ``DATASET/``::

    images/000000.png      RGB image (W×H; 256×256 for series 1)
    masks/000000.png       uint8 class ids, 0 = background (series 2; series 1 if write_masks)
    instances/000000.png   uint16 instance ids (1 = primary part, 2… = extra parts, 0 = none)
    labels/000000.json     one label line per sample (the commit marker, kept for resume)
    labels.jsonl           every label line, in index order (rebuilt from labels/ at the end)
    manifest.json          config, seed, input sha256s, skipped inputs, counts, version,
                           the dataset variant (A–D, ``variant``) and ``warnings``

Every sample's randomness is ``sample_rng(seed, index)``, so the bytes do not
depend on ``workers`` or on interruptions. Rerunning into the same folder with
the same config and inputs resumes (done samples are kept); a different config
or different inputs is a :class:`DatasetError`.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic
from binpick.errors import CalibrationError, ConfigError, DatasetError, ImageError
from binpick.geometry.camera import CameraIntrinsics
from binpick.synth.config import SynthConfig
from binpick.synth.grid import candidate_shape, keep_indices
from binpick.synth.png import BandPNG
from binpick.synth.inputs import ImageSource, InterferentSpec, PartSpec, load_backgrounds, load_cutouts
from binpick.synth.resize import intrinsics_for_size
from binpick.synth.sample import Job, render_sample, resize_background
from binpick.synth.writer import encode_png, label_line, png_params, sample_done, sample_paths, write_atomic

__all__ = ["synthesize", "prepare_job", "SynthesisReport", "FORMAT"]

FORMAT = "binpick-synth/1"
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SynthesisReport:
    """What a :func:`synthesize` call did. ``seconds``: wall time of the whole call."""

    out_dir: Path
    n_samples: int
    n_rendered: int
    n_reused: int
    skipped_backgrounds: tuple[dict[str, str], ...]
    seconds: float


def prepare_job(
    backgrounds: Sequence[ImageSource], parts: Sequence[PartSpec], *, view_size_m: tuple[float, float],
    camera: CameraIntrinsics | None, no_distortion: bool, config: SynthConfig,
    interferents: Sequence[InterferentSpec] = (), class_names: dict[int, str] | None = None,
    variant_info: dict[str, Any] | None = None, warnings: Sequence[str] = (),
) -> tuple[Job, dict[str, Any]]:
    """Check every input and build the :class:`Job` and the manifest (without counts of labels).

    Raises:
        CalibrationError: no ``camera`` and not ``no_distortion``; calibration of another camera.
        ImageError, DatasetError, ConfigError: bad inputs (one line, naming the input and the fix).
    """
    if camera is None and not no_distortion:
        raise CalibrationError("no camera calibration (k1, k2) given: calibrate the camera first, or synthesise "
                               "without distortion (no_distortion=true) to use mu = 1",
                               setting=("no_distortion", "true"), scope="synthesis")
    if len(view_size_m) != 2 or not all(np.isfinite(v) and v > 0 for v in view_size_m):
        raise ConfigError(f"view_size_m must be (w_back, h_back) in metres, both > 0, got {view_size_m!r}")
    view = (float(view_size_m[0]), float(view_size_m[1]))
    if not parts:
        raise DatasetError("no part cut-outs given: add at least one RGBA cut-out of a target part")
    bgs, skipped = load_backgrounds(backgrounds)
    cuts = load_cutouts(parts, "part")
    inter = load_cutouts(interferents, "interferent")
    if config.interferents[1] > 0 and not inter:
        raise ConfigError("config asks for interferents but none were given: "
                          "pass interferent cut-outs or set interferents=(0, 0)")
    for c in (*cuts, *inter):
        if c.size_m[0] > view[0] or c.size_m[1] > view[1]:
            raise ImageError(f"cut-out {c.name} ({c.size_m[0]:g} x {c.size_m[1]:g} m) is larger than the "
                             f"background view ({view[0]:g} x {view[1]:g} m): check both sizes in metres")
    use_intr = None if no_distortion else camera
    intr = tuple(None if use_intr is None else intrinsics_for_size(use_intr, b.rgb.shape[1], b.rgb.shape[0], b.name)
                 for b in bgs)
    shape = candidate_shape(len(bgs), len(cuts), config.n_theta, config.n_y, config.n_x)
    n_comb = int(np.prod(shape))
    kept = keep_indices(n_comb, config.keep_fraction, config.seed)
    if config.max_samples is not None:
        kept = kept[: config.max_samples]
    job = Job(config, view, tuple(bgs), tuple(resize_background(b.rgb, config.image_size) for b in bgs),
              intr, tuple(cuts), tuple(inter), kept, shape)
    names = {c.class_id: c.name for c in reversed(cuts)} | {int(k): v for k, v in (class_names or {}).items()}
    manifest: dict[str, Any] = {
        "format": FORMAT, "binpick_version": __version__, "config": config.to_dict(), "seed": config.seed,
        "view_m": list(view), "no_distortion": bool(no_distortion),
        "camera": None if camera is None else camera.to_dict(),
        "distortion_model": "radial k1, k2 only (paper eq 3-4, 8-9); p1, p2, k3 are not used",
        "inputs": {
            "backgrounds": [{"name": b.name, "sha256": b.sha256, "size_px": [b.rgb.shape[1], b.rgb.shape[0]]}
                            for b in bgs],
            "skipped_backgrounds": skipped,
            "parts": [{"name": c.name, "class_id": c.class_id, "size_m": list(c.size_m),
                       "size_px": [c.width, c.height], "sha256": c.sha256} for c in cuts],
            "interferents": [{"name": c.name, "size_m": list(c.size_m), "size_px": [c.width, c.height],
                              "sha256": c.sha256} for c in inter],
        },
        "classes": {str(k): names[k] for k in sorted(names)},
        "variant": variant_info,
        "warnings": [str(w) for w in warnings],
    }
    fp = hashlib.sha256(json.dumps(manifest, sort_keys=True, default=str).encode()).hexdigest()
    manifest["fingerprint"] = fp
    manifest["counts"] = {"combinations": n_comb, "samples": int(len(kept)), "backgrounds": len(bgs),
                          "skipped_backgrounds": len(skipped), "parts": len(cuts), "interferents": len(inter),
                          "warnings": len(manifest["warnings"])}
    return job, manifest


# ----------------------------------------------------------------------------- workers

_JOB: Job | None = None
_OUT: Path | None = None
_FSYNC = False
_PNG: BandPNG | None = None


def _init_worker(job: Job | None, out_dir: Path, fsync: bool) -> None:
    global _JOB, _OUT, _FSYNC, _PNG
    cv2.setNumThreads(1)
    if job is not None:  # spawn: the job comes pickled; fork: inherited
        _JOB = job
    _OUT, _FSYNC = out_dir, fsync
    assert _JOB is not None
    _PNG = BandPNG(_JOB.config.png_compression, _JOB.config.png_strategy == "huffman")


def _reset_worker() -> None:
    global _JOB, _OUT, _PNG
    _JOB, _OUT, _PNG = None, None, None


def _write_sample(job: Job, out_dir: Path, index: int, fsync: bool) -> None:
    cfg = job.config
    s = render_sample(job, index)
    paths = sample_paths(out_dir, index, cfg)
    assert _PNG is not None
    write_atomic(paths["image"], _PNG.encode(s.image, s.base_key, s.dirty_rows), fsync)
    label = {**s.label, "file": f"images/{index:06d}.png"}
    if "mask" in paths:
        write_atomic(paths["mask"], encode_png(s.class_mask, png_params(cfg, False)), fsync)
        label["mask"] = f"masks/{index:06d}.png"
    if "instances" in paths:
        write_atomic(paths["instances"], encode_png(s.instances, png_params(cfg, False)), fsync)
        label["instances"] = f"instances/{index:06d}.png"
    write_atomic(paths["label"], label_line(label), fsync)


def _run_chunk(indices: list[int]) -> int:
    assert _JOB is not None and _OUT is not None
    for i in indices:
        _write_sample(_JOB, _OUT, i, _FSYNC)
    return len(indices)


def _rich_progress(total: int) -> tuple[Progress, Callable[[], None]]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress as RP, TimeRemainingColumn

    bar = RP("synthesising", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(), transient=True)
    task = bar.add_task("samples", total=total)
    bar.start()
    return (lambda done, _t: bar.update(task, completed=done)), bar.stop


def synthesize(
    out_dir: str | Path, backgrounds: Sequence[ImageSource], parts: Sequence[PartSpec], *,
    view_size_m: tuple[float, float], camera: CameraIntrinsics | None = None, no_distortion: bool = False,
    config: SynthConfig | None = None, interferents: Sequence[InterferentSpec] = (),
    class_names: dict[int, str] | None = None, workers: int = 1, progress: Progress | bool | None = None,
    mp_context: str | None = None, fsync: bool = False, variant_info: dict[str, Any] | None = None,
    warnings: Sequence[str] = (),
) -> SynthesisReport:
    """Synthesise (or resume) the dataset of ``config`` into ``out_dir``.

    Args:
        out_dir: dataset folder (created; resumed when it holds the same run).
        backgrounds: RGB uint8 arrays or image paths (unreadable files are skipped and listed).
        parts: target cut-outs (RGBA, class id, size in metres).
        view_size_m: ``(w_back, h_back)``, metres of the working plane the backgrounds cover.
        camera: calibration of the background camera (k1, k2 used), or None with ``no_distortion``.
        no_distortion: μ = 1 everywhere (no calibration needed).
        config: :class:`SynthConfig` (default: series 1 of the paper).
        interferents: non-target cut-outs (used when ``config.interferents`` allows).
        class_names: ``{class_id: name}`` for the manifest / COCO (default: part names).
        workers: processes; the output does not depend on it.
        progress: ``callback(done, total)``, True for a rich bar, None for silence. An
            exception raised by the callback stops the run; rerun to resume.
        mp_context: ``"fork"`` (default where available) or ``"spawn"``.
        fsync: fsync every per-sample file (slow; for power-loss safety).
        variant_info: the dataset variant (A–D) and what it selected, for ``manifest["variant"]``.
        warnings: lines recorded in ``manifest["warnings"]`` (counted in ``counts.warnings``).
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    cfg = config or SynthConfig()
    job, manifest = prepare_job(backgrounds, parts, view_size_m=view_size_m, camera=camera,
                                no_distortion=no_distortion, config=cfg, interferents=interferents,
                                class_names=class_names, variant_info=variant_info, warnings=warnings)
    _claim_folder(out, manifest)
    n = len(job.candidates)
    todo = [i for i in range(n) if not sample_done(out, i, cfg)]
    stop = None
    if progress is True:
        progress, stop = _rich_progress(n)
    done = n - len(todo)
    try:
        if progress:
            progress(done, n)
        if workers <= 1 or len(todo) < 2:
            _init_worker(job, out, fsync)
            threads = cv2.getNumThreads()
            try:
                for i in todo:
                    _write_sample(job, out, i, fsync)
                    done += 1
                    if progress:
                        progress(done, n)
            finally:
                cv2.setNumThreads(threads)
                _reset_worker()
        else:
            _parallel(job, out, todo, workers, mp_context, fsync, progress, done, n)
    finally:
        if stop is not None:
            stop()
    _merge(out, job, manifest)
    return SynthesisReport(out, n, len(todo), n - len(todo), tuple(manifest["inputs"]["skipped_backgrounds"]),
                           time.perf_counter() - t0)


def _parallel(job: Job, out: Path, todo: list[int], workers: int, mp_context: str | None, fsync: bool,
              progress: Progress | None, done: int, n: int) -> None:
    global _JOB
    method = mp_context or ("fork" if sys.platform.startswith("linux") else "spawn")
    ctx = mp.get_context(method)
    size = max(1, min(64, len(todo) // (workers * 8)))
    chunks = [todo[k:k + size] for k in range(0, len(todo), size)]
    _JOB = job if method == "fork" else None
    try:
        with ctx.Pool(workers, initializer=_init_worker,
                      initargs=(None if method == "fork" else job, out, fsync)) as pool:
            for k in pool.imap_unordered(_run_chunk, chunks):
                done += k
                if progress:
                    progress(done, n)
    finally:
        _reset_worker()


def _claim_folder(out: Path, manifest: dict[str, Any]) -> None:
    """Create the folders; refuse a folder holding another run; drop stale temp files."""
    mpath = out / "manifest.json"
    if mpath.is_file():
        try:
            old = json.loads(mpath.read_text())
        except (OSError, ValueError):
            raise DatasetError(f"{mpath} is unreadable: delete the dataset folder and run again") from None
        if old.get("fingerprint") != manifest["fingerprint"]:
            raise DatasetError(f"{out} holds a dataset made with another config or other inputs: "
                               "write to a new folder or delete it")
    elif out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out} is not empty and has no manifest.json: choose an empty or new folder")
    for sub in ("images", "masks", "instances", "labels"):
        d = out / sub
        d.mkdir(parents=True, exist_ok=True)
        for tmp in d.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)
    write_json_atomic(mpath, {**manifest, "complete": False})


def _merge(out: Path, job: Job, manifest: dict[str, Any]) -> None:
    """Concatenate ``labels/*.json`` (index order) into ``labels.jsonl``; final manifest."""
    n = len(job.candidates)
    lines = [(out / "labels" / f"{i:06d}.json").read_bytes() for i in range(n)]
    write_bytes_atomic(out / "labels.jsonl", b"".join(lines))
    n_inst = sum(sum(1 for p in json.loads(b)["parts"] if p["visible_px"] > 0) for b in lines)
    for sub in ("masks", "instances"):
        if not any((out / sub).iterdir()):
            (out / sub).rmdir()
    counts = {**manifest["counts"], "visible_part_instances": n_inst}
    layout = {"images": "images/NNNNNN.png", "labels": "labels.jsonl", "per_sample_labels": "labels/NNNNNN.json"}
    if job.config.masks_on:
        layout["masks"] = "masks/NNNNNN.png (uint8 class id, 0 = background)"
    if job.config.instances_on:
        layout["instances"] = "instances/NNNNNN.png (uint16 instance id, 0 = none)"
    write_json_atomic(out / "manifest.json", {**manifest, "counts": counts, "layout": layout, "complete": True})
