"""A labelled bin folder of mixed image sizes made from one of a single size: a stand-in for real photos.

Real phone photos of a bin come in many sizes (640×352 up to 1877×1408) and at many zooms, so the
parts' size in pixels spreads several times. This turns a labelled folder (``binpick bins capture`` or
``binpick bins import``) into one like that: each output image is a random window of a source image
(aspect ratio drawn from ``aspect``), scaled by a factor drawn log-uniformly from ``scale`` (the parts'
size in pixels, relative to the source) and clipped to ``min_wh`` … ``max_wh``. The instance ids are
scaled with nearest neighbour and the surface/border mask is drawn again from them, the border band
scaled alike (:func:`binpick.synth.border_labels.surface_border_mask`), as if the photo had been
annotated at that size. The folder is a dataset the trainer and ``binpick eval segmentation`` read.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.errors import ConfigError, DatasetError
from binpick.synth.border_labels import surface_border_mask
from binpick.synth.writer import label_line
from binpick.training.data import read_index

__all__ = ["MixedSizeConfig", "write_mixed_size_proxy"]


@dataclass(frozen=True)
class MixedSizeConfig:
    """How the proxy's images differ from their source.

    Attributes:
        copies: output images per source image.
        scale: ``(low, high)`` factor of the parts' size in pixels against the source, drawn log-uniformly
            (``(1.1, 3.3)``: a 3× spread).
        aspect: ``(low, high)`` width / height of the output images (phone photos: 4:3 to 16:9).
        min_wh, max_wh: output size limits ``(width, height)`` in pixels.
        seed: every draw derives from it.
    """

    copies: int = 1
    scale: tuple[float, float] = (1.1, 3.3)
    aspect: tuple[float, float] = (1.33, 1.82)
    min_wh: tuple[int, int] = (640, 352)
    max_wh: tuple[int, int] = (1877, 1408)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.copies < 1:
            raise ConfigError(f"copies must be >= 1, got {self.copies}")
        for name in ("scale", "aspect"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ConfigError(f"{name} must be (low, high) with 0 < low <= high, got {getattr(self, name)}")
        if not (0 < self.min_wh[0] <= self.max_wh[0] and 0 < self.min_wh[1] <= self.max_wh[1]):
            raise ConfigError(f"need 0 < min_wh <= max_wh (width, height), got {self.min_wh} and {self.max_wh}")


def _log_uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = (float(v) for v in lo_hi)
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _window(rng: np.random.Generator, src_wh: tuple[int, int], cfg: MixedSizeConfig
            ) -> tuple[int, int, int, int, float]:
    """A source window ``(u0, v0, w, h)`` and its scale to the output: the output's width drawn log-uniformly
    within the limits, the window as wide as that width over the drawn scale allows (at most the source),
    the scale nudged where the source is too small for the limits."""
    sw, sh = src_wh
    scale, aspect = _log_uniform(rng, cfg.scale), _log_uniform(rng, cfg.aspect)
    out_w = _log_uniform(rng, (cfg.min_wh[0], cfg.max_wh[0]))
    w = min(float(sw), out_w / scale)
    h = w / aspect
    if h > sh:
        h = float(sh)
        w = min(float(sw), h * aspect)
    scale = max(scale, cfg.min_wh[0] / w, cfg.min_wh[1] / h)
    scale = min(scale, cfg.max_wh[0] / w, cfg.max_wh[1] / h)
    wi, hi = max(8, min(sw, round(w))), max(8, min(sh, round(h)))
    u0, v0 = int(rng.integers(0, sw - wi + 1)), int(rng.integers(0, sh - hi + 1))
    return u0, v0, wi, hi, scale


def write_mixed_size_proxy(src_dir: Path, out_dir: Path, cfg: MixedSizeConfig) -> dict:
    """Write the mixed-size folder of the labelled folder ``src_dir`` into ``out_dir``; returns its manifest.

    The manifest is the source's with ``n_samples``, ``fingerprint`` and ``mixed_size`` (the config) set;
    each label line keeps ``instance_class`` and adds ``source``, ``window_xywh``, ``scale`` and ``border_px``.

    Raises:
        DatasetError: ``src_dir`` is not a labelled folder with instance images.
    """
    index = read_index(src_dir)
    if "instances" not in index.labels[0] or "instance_class" not in index.labels[0]:
        raise DatasetError(f"{src_dir} has no instance images: capture or import labelled bins into it first",
                           step="capture_bins", inputs={"out": src_dir})
    n_obj = int(index.manifest["n_object_classes"])
    border0 = int(index.manifest.get("border_px", index.manifest.get("capture", {}).get("border_px", 8)))
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 7]))
    out, lines = Path(out_dir), []
    for label in index.labels:
        bgr = cv2.imread(str(index.root / label["file"]), cv2.IMREAD_COLOR)
        ids = cv2.imread(str(index.root / label["instances"]), cv2.IMREAD_UNCHANGED)
        if bgr is None or ids is None:
            continue
        classes = {int(k): int(v) for k, v in label["instance_class"].items()}
        for _ in range(cfg.copies):
            u0, v0, w, h, scale = _window(rng, (bgr.shape[1], bgr.shape[0]), cfg)
            size = (max(1, round(w * scale)), max(1, round(h * scale)))
            crop = bgr[v0:v0 + h, u0:u0 + w]
            img = cv2.resize(crop, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
            inst = cv2.resize(ids[v0:v0 + h, u0:u0 + w], size, interpolation=cv2.INTER_NEAREST)
            seen = {int(i) for i in np.unique(inst)} - {0}
            own = {k: v for k, v in classes.items() if k in seen}
            border = max(1, round(border0 * scale))
            mask = surface_border_mask(inst.astype(np.int32), own, n_obj, border)
            stem = f"{len(lines):06d}"
            write_png_atomic(out / "images" / f"{stem}.png", np.ascontiguousarray(img[..., ::-1]))
            write_png_atomic(out / "masks" / f"{stem}.png", mask)
            write_png_atomic(out / "instances" / f"{stem}.png", inst.astype(np.uint16))
            lines.append({"file": f"images/{stem}.png", "mask": f"masks/{stem}.png",
                          "instances": f"instances/{stem}.png", "source": label["file"],
                          "window_xywh": [u0, v0, w, h], "scale": round(scale, 4), "border_px": border,
                          "instance_class": {str(k): v for k, v in own.items()}})
    body = b"".join(label_line(lb) for lb in lines)
    write_bytes_atomic(out / "labels.jsonl", body)
    manifest = {**json.loads(json.dumps(index.manifest)), "n_samples": len(lines), "complete": True,
                "fingerprint": hashlib.sha256(body).hexdigest()[:16], "mixed_size": asdict(cfg),
                "mixed_size_source": str(src_dir)}
    write_json_atomic(out / "manifest.json", manifest)
    return manifest
