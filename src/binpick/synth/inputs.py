"""Inputs of a synthesis run: backgrounds, RGBA cut-outs, their checks and hashes.

Images are RGB / RGBA ``uint8`` arrays, ``(H, W, 3)`` / ``(H, W, 4)``, alpha = mask.
A path is read with OpenCV (BGR on disk → RGB here). Every error is one line
naming the image and the fix.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.errors import ConfigError, DatasetError, ImageError

__all__ = ["PartSpec", "InterferentSpec", "CutOut", "Background", "load_backgrounds", "load_cutouts",
           "ImageSource"]

ImageSource = np.ndarray | str | Path


@dataclass(frozen=True, eq=False)
class PartSpec:
    """A target part's cut-out.

    Attributes:
        image: ``(H, W, 4)`` RGBA uint8 array or a path to an RGBA PNG; alpha > 0 is the part.
        class_id: label value in masks, 1–255.
        size_m: ``(w_obj, h_obj)``, metres covered by the whole cut-out image.
        name: shown in labels and errors (default: the file name or ``part[i]``).
    """

    image: ImageSource
    class_id: int
    size_m: tuple[float, float]
    name: str = ""


@dataclass(frozen=True, eq=False)
class InterferentSpec:
    """A non-target object's cut-out (never labelled); fields as :class:`PartSpec`."""

    image: ImageSource
    size_m: tuple[float, float]
    name: str = ""


@dataclass(frozen=True, eq=False)
class CutOut:
    """A checked cut-out. ``premul``: ``(H, W, 4)`` uint8, RGB premultiplied by alpha."""

    name: str
    class_id: int
    size_m: tuple[float, float]
    premul: np.ndarray
    sha256: str

    @property
    def width(self) -> int:
        return int(self.premul.shape[1])

    @property
    def height(self) -> int:
        return int(self.premul.shape[0])


@dataclass(frozen=True, eq=False)
class Background:
    """A checked background: ``rgb`` ``(H, W, 3)`` uint8."""

    name: str
    rgb: np.ndarray
    sha256: str


def _array_sha256(a: np.ndarray) -> str:
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


class _Unreadable(Exception):
    pass


def _read(src: ImageSource, name: str) -> tuple[np.ndarray, str]:
    """Decode ``src`` to an RGB(A)/grey uint8 array; return it with its sha256."""
    if isinstance(src, np.ndarray):
        return src, _array_sha256(src)
    path = Path(src)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise _Unreadable(f"cannot read {name}: {e.strerror or e}") from None
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    if img is None:
        raise _Unreadable(f"{name} is not a readable image (corrupt or unknown format)")
    if img.ndim == 3 and img.shape[2] == 3:
        img = img[..., ::-1]
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[..., [2, 1, 0, 3]]
    return np.ascontiguousarray(img), hashlib.sha256(data).hexdigest()


def _channels(img: np.ndarray) -> int:
    return 1 if img.ndim == 2 else int(img.shape[2])


def _check_uint8(img: np.ndarray, name: str) -> None:
    if img.dtype != np.uint8:
        raise ImageError(f"{name} is {img.dtype} but must be 8-bit (uint8): convert it to 8 bits per channel")
    if img.ndim not in (2, 3) or min(img.shape[:2]) < 1:
        raise ImageError(f"{name} has shape {img.shape}; expected (H, W, channels)")


def load_backgrounds(sources: Sequence[ImageSource]) -> tuple[list[Background], list[dict[str, str]]]:
    """Check and decode backgrounds; an unreadable file is skipped, not fatal.

    Returns:
        The good backgrounds, and ``[{"name", "reason"}]`` for the skipped ones.

    Raises:
        ImageError: a readable background is not 3-channel RGB uint8.
        DatasetError: no background is usable.
    """
    good, skipped = [], []
    for i, src in enumerate(sources):
        name = str(src) if not isinstance(src, np.ndarray) else f"background[{i}]"
        try:
            img, sha = _read(src, name)
        except _Unreadable as e:
            skipped.append({"name": name, "reason": str(e)})
            continue
        _check_uint8(img, name)
        if _channels(img) != 3:
            kind = "greyscale (1 channel)" if _channels(img) == 1 else f"{_channels(img)}-channel"
            raise ImageError(f"background {name} is {kind}; backgrounds must be RGB (3 channels): convert it to RGB")
        good.append(Background(name, img, sha))
    if not good:
        detail = "; ".join(s["reason"] for s in skipped[:3]) or "the list is empty"
        raise DatasetError(f"no usable background among {len(sources)} given ({detail}): add readable RGB images")
    return good, skipped


def _check_size(size_m: Sequence[float], name: str) -> tuple[float, float]:
    if len(size_m) != 2 or not all(math.isfinite(float(v)) and float(v) > 0 for v in size_m):
        raise ConfigError(f"size_m of {name} must be (width, height) in metres, both > 0, got {size_m!r}")
    return float(size_m[0]), float(size_m[1])


def load_cutouts(specs: Sequence[PartSpec | InterferentSpec], kind: str = "part") -> list[CutOut]:
    """Check and decode RGBA cut-outs (``kind`` is "part" or "interferent", for messages).

    Raises:
        ImageError: unreadable, not uint8 RGBA, or an all-transparent alpha.
        ConfigError: a bad class id or physical size.
    """
    out = []
    for i, spec in enumerate(specs):
        src = spec.image
        name = spec.name or (Path(src).name if not isinstance(src, np.ndarray) else f"{kind}[{i}]")
        label = f"{kind} {name}" if isinstance(src, np.ndarray) else f"{kind} {src}"
        try:
            img, sha = _read(src, label)
        except _Unreadable as e:
            raise ImageError(f"{e}: re-export the cut-out as an RGBA PNG") from None
        _check_uint8(img, label)
        if _channels(img) != 4:
            raise ImageError(f"{label} has {_channels(img)} channel(s) but cut-outs need RGBA (alpha = mask): "
                             "save it as a PNG with an alpha channel")
        if not img[..., 3].any():
            raise ImageError(f"{label} has an empty mask (alpha is 0 everywhere): cut the part out again")
        class_id = 0
        if isinstance(spec, PartSpec):
            class_id = spec.class_id
            if isinstance(class_id, bool) or not isinstance(class_id, (int, np.integer)) or not 1 <= class_id <= 255:
                raise ConfigError(f"class_id of {label} must be an integer 1–255 (0 is background), got {class_id!r}")
        out.append(CutOut(name, int(class_id), _check_size(spec.size_m, label), premultiply(img), sha))
    return out


def premultiply(rgba: np.ndarray) -> np.ndarray:
    """``(H, W, 4)`` uint8 RGBA → RGB·α/255 (rounded) with α kept, uint8."""
    a = rgba[..., 3:4].astype(np.uint16)
    rgb = (rgba[..., :3].astype(np.uint16) * a + 127) // 255
    return np.ascontiguousarray(np.concatenate([rgb.astype(np.uint8), rgba[..., 3:4]], axis=2))
