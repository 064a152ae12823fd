"""Read a ``binpick synth`` dataset folder into memory as uint8 arrays.

Layout (see :mod:`binpick.synth.dataset`)::

    DATASET/manifest.json       must exist and say ``"complete": true``
    DATASET/labels.jsonl        one JSON per sample: ``file``, ``label_mn`` (series 1), ``mask`` (series 2)
    DATASET/images/NNNNNN.png   RGB
    DATASET/masks/NNNNNN.png    uint8 class ids, 0 = background

Images are resized to the network input once, at load (INTER_AREA, as
:func:`binpick.models.predictor.resize_image` does at run time); masks with
nearest neighbour. Datasets are at most a few thousand small images, so
everything stays in memory (2,400 × 256×256 RGB = 470 MB).

Class-map datasets (``unet``) may hold images of many sizes (real photos):
:func:`load_class_maps` letterboxes them (aspect kept, zero padding,
:mod:`binpick.perception.letterbox`) and stretches a dataset of one size as before.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.errors import DatasetError
from binpick.models.predictor import resize_image, resize_mask
from binpick.perception.letterbox import letterbox, letterbox_image, letterbox_labels

__all__ = ["DatasetIndex", "load_class_maps", "load_images", "load_masks", "load_points", "read_index",
           "split_indices"]


@dataclass(frozen=True)
class DatasetIndex:
    """The manifest and the label lines of a dataset folder (no pixels yet)."""

    root: Path
    manifest: dict[str, Any]
    labels: tuple[dict[str, Any], ...]

    @property
    def n_classes(self) -> int:
        """Background + the largest class id in the manifest (at least 2)."""
        ids = [int(k) for k in self.manifest.get("classes", {})] or [1]
        return max(2, max(ids) + 1)


def read_index(data_dir: Path, max_samples: int | None = None, min_samples: int = 2) -> DatasetIndex:
    """Check ``data_dir`` is a complete synth dataset and read its labels (the first ``max_samples``).

    ``min_samples``: fewer labels are an error (training needs a training and a validation sample;
    scoring a model needs one).

    Raises:
        DatasetError: missing folder, manifest or labels; an unfinished synthesis run.
    """
    root = Path(data_dir)
    fix = "synthesise it there from a photo folder"
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist: {fix}", step="synthesise", inputs={"out": root})
    mpath, lpath = root / "manifest.json", root / "labels.jsonl"
    if not mpath.is_file():
        raise DatasetError(f"{root} has no manifest.json, so it is not a binpick dataset: {fix}", step="synthesise",
                           inputs={"out": root})
    try:
        manifest = json.loads(mpath.read_text())
    except (OSError, ValueError):
        raise DatasetError(f"{mpath} is unreadable: synthesise the dataset again") from None
    if not manifest.get("complete", False) or not lpath.is_file():
        raise DatasetError(f"{root} is an unfinished synthesis run: run the same synthesis again to finish it",
                           step="synthesise", inputs={"out": root})
    lines = [ln for ln in lpath.read_text().splitlines() if ln.strip()]
    if max_samples is not None:
        lines = lines[:max_samples]
    try:
        labels = tuple(json.loads(ln) for ln in lines)
    except ValueError:
        raise DatasetError(f"{lpath} has a malformed line: synthesise the dataset again") from None
    if len(labels) < min_samples:
        raise DatasetError(f"{root} has {len(labels)} samples; {'training' if min_samples >= 2 else 'scoring'} "
                           f"needs at least {min_samples}")
    return DatasetIndex(root, manifest, labels)


def _read(path: Path, flags: int) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise DatasetError(f"cannot read {path}: the dataset is damaged, synthesise it again")
    return img


def _parallel(fn, items: list[Any]) -> list[Any]:
    # cv2 decoding releases the GIL, so threads scale without copying arrays between processes
    with ThreadPoolExecutor(max_workers=4) as pool:
        return list(pool.map(fn, items))


def load_images(index: DatasetIndex, size: tuple[int, int]) -> np.ndarray:
    """``(N, h, w, 3)`` uint8 RGB images resized to ``size = (w, h)``."""

    def one(label: dict[str, Any]) -> np.ndarray:
        bgr = _read(index.root / label["file"], cv2.IMREAD_COLOR)
        return resize_image(np.ascontiguousarray(bgr[..., ::-1]), size)

    return np.stack(_parallel(one, list(index.labels)))


def load_masks(index: DatasetIndex, size: tuple[int, int]) -> np.ndarray:
    """``(N, h, w)`` uint8 class-id masks resized (nearest) to ``size = (w, h)``.

    Raises:
        DatasetError: the dataset has no masks (series 1 without ``write_masks``).
    """
    if "mask" not in index.labels[0]:
        raise DatasetError(f"{index.root} has no masks: the segmenter trains on a level-2 dataset (synthesise "
                           "one at level 2)", step="synthesise", inputs={"level": 2})

    def one(label: dict[str, Any]) -> np.ndarray:
        m = _read(index.root / label["mask"], cv2.IMREAD_UNCHANGED)
        return resize_mask(m.astype(np.uint8, copy=False), size)

    return np.stack(_parallel(one, list(index.labels)))


def load_class_maps(index: DatasetIndex, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, str]:
    """``(N, h, w, 3)`` uint8 RGB images, ``(N, h, w)`` uint8 class masks at ``size = (w, h)``, and how they
    were brought there: ``"stretch"`` (every image has one size: resized as :func:`load_images` and
    :func:`load_masks` do) or ``"letterbox"`` (mixed sizes: aspect kept, centred, zero padding, which is
    background in the masks).

    Raises:
        DatasetError: no masks, an unreadable file, or a mask whose size is not its image's.
    """
    if "mask" not in index.labels[0]:
        raise DatasetError(f"{index.root} has no masks: capture or import labelled bins into it",
                           step="capture_bins", inputs={"out": index.root})

    def one(label: dict[str, Any]) -> tuple[tuple[int, int], tuple[np.ndarray, ...]]:
        rgb = np.ascontiguousarray(_read(index.root / label["file"], cv2.IMREAD_COLOR)[..., ::-1])
        mask = _read(index.root / label["mask"], cv2.IMREAD_UNCHANGED).astype(np.uint8, copy=False)
        if mask.shape != rgb.shape[:2]:
            raise DatasetError(f"{index.root / label['mask']} is {mask.shape[1]}x{mask.shape[0]} px but its image "
                               f"is {rgb.shape[1]}x{rgb.shape[0]}: import or capture the dataset again")
        box = letterbox((rgb.shape[1], rgb.shape[0]), size)
        return (rgb.shape[1], rgb.shape[0]), (resize_image(rgb, size), resize_mask(mask, size),
                                               letterbox_image(rgb, box), letterbox_labels(mask, box))

    loaded = _parallel(one, list(index.labels))
    mode = "stretch" if len({wh for wh, _ in loaded}) == 1 else "letterbox"
    k = 0 if mode == "stretch" else 2
    return np.stack([a[k] for _, a in loaded]), np.stack([a[k + 1] for _, a in loaded]), mode


def load_points(index: DatasetIndex) -> np.ndarray:
    """``(N, 2)`` float32 paste points ``(m, n)`` in [0, 1]² of the primary part (series 1)."""
    if "label_mn" not in index.labels[0]:
        raise DatasetError(f"{index.root} has no (m, n) labels: the locator trains on a level-1 dataset "
                           "(synthesise one at level 1)", step="synthesise", inputs={"level": 1})
    return np.asarray([lb["label_mn"] for lb in index.labels], np.float32)


def split_indices(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic ``(train, val)`` index arrays: a seeded permutation, the first ``val_fraction`` held out."""
    perm = np.random.default_rng(np.random.SeedSequence([int(seed), 0x73706C74])).permutation(n)  # "splt"
    n_val = min(n - 1, max(1, round(val_fraction * n)))
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])
