"""Frames from image files: a colour image, its depth image, the camera's calibration and pose.

* Colour: any image OpenCV reads (PNG, JPEG, …), 8-bit; grey images become three channels.
* Depth: float32 ``.npy`` in metres, or a 16-bit PNG/TIFF in units of ``depth_scale`` metres (0.001 for
  the millimetres RealSense and Kinect write); 0 and NaN are holes. A depth image of another size than
  the colour image is resized to it (nearest neighbour: holes stay holes) when the aspect ratios match.
* Pairing: colour and depth files pair by stem, once a trailing ``color``/``colour``/``rgb``/``depth``
  token (after ``.``, ``_`` or ``-``) is taken off: ``bin-cam0.color.png`` ↔ ``bin-cam0.depth.png``,
  ``image_0003_rgb.png`` ↔ ``image_0003_depth.png``, ``a.png`` ↔ ``a.npy``.

A file that cannot be read is not an exception: :func:`load_frame` returns the reason, and the caller
skips and counts it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.cell.interface import Frame
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["COLOR_SUFFIXES", "DEPTH_SUFFIXES", "FilePair", "pair_files", "read_color", "read_depth", "load_frame"]

COLOR_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
DEPTH_SUFFIXES = (".npy", ".png", ".tif", ".tiff")
_TOKEN = re.compile(r"[._-](color|colour|rgb|depth)$", re.IGNORECASE)
_DEPTH_TOKEN = re.compile(r"[._-]depth$", re.IGNORECASE)
MAX_PIXELS = 40_000_000  # larger images are refused (a 20,000 × 20,000 image would take GBs)


@dataclass(frozen=True)
class FilePair:
    """A colour file and its depth file (None: no depth)."""

    rgb: Path
    depth: Path | None


def pair_key(path: Path) -> str:
    """The stem a colour and its depth image share."""
    return _TOKEN.sub("", path.stem)


def _listing(path: Path, suffixes: tuple[str, ...], what: str) -> list[Path]:
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in suffixes)
    if path.exists():
        return [path]
    raise ConfigError(f"{what} {path} does not exist; give an image file or a folder of them")


def pair_files(rgb: Path, depth: Path | None = None) -> tuple[list[FilePair], list[tuple[str, str]]]:
    """The colour files of ``rgb`` (a file or a folder) with their depth files from ``depth`` (a file or a
    folder, which may be the colour folder itself), and ``(file, reason)`` for colour files whose depth is
    missing. Files whose stem ends in a depth token are depth, never colour."""
    colors = [p for p in _listing(Path(rgb), COLOR_SUFFIXES, "colour") if not _DEPTH_TOKEN.search(p.stem)
              or not Path(rgb).is_dir()]
    if not colors:
        raise ConfigError(f"colour path {rgb}: no colour images ({', '.join(COLOR_SUFFIXES)}) in it")
    if depth is None:
        return [FilePair(c, None) for c in colors], []
    same_folder = Path(depth).resolve() == Path(rgb).resolve()
    depths = [p for p in _listing(Path(depth), DEPTH_SUFFIXES, "depth")
              if p not in colors and (not same_folder or p.suffix.lower() == ".npy" or _DEPTH_TOKEN.search(p.stem))]
    if Path(depth).is_file() and len(colors) == 1:
        return [FilePair(colors[0], Path(depth))], []
    by_key: dict[str, Path] = {}
    for d in depths:
        by_key.setdefault(pair_key(d), d)
    pairs, missing = [], []
    for c in colors:
        d = by_key.get(pair_key(c))
        if d is None:
            missing.append((str(c), f"no depth file with stem {pair_key(c)!r} in {depth}"))
        else:
            pairs.append(FilePair(c, d))
    return pairs, missing


def read_color(path: Path) -> tuple[np.ndarray | None, str]:
    """``((H, W, 3) uint8 RGB, "")`` or ``(None, reason)``."""
    import cv2

    if path.stat().st_size == 0:
        return None, "empty file"
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        return None, "not an image OpenCV can read (truncated or another format)"
    if img.size == 0 or img.shape[0] < 2 or img.shape[1] < 2:
        return None, f"image is {img.shape[1] if img.ndim > 1 else 0}x{img.shape[0]} pixels"
    if img.shape[0] * img.shape[1] > MAX_PIXELS:
        return None, f"image is {img.shape[1]}x{img.shape[0]} pixels, above the {MAX_PIXELS:,}-pixel limit"
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(float(img.max()), 1.0))
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    else:
        return None, f"image has {img.shape[2]} channels (1, 3 or 4 expected)"
    return np.ascontiguousarray(img), ""


def read_depth(path: Path, depth_scale: float | None) -> tuple[np.ndarray | None, str]:
    """``((H, W) float32 metres, 0 at holes, "")`` or ``(None, reason)``; a ``.npy`` is metres already,
    an integer image is multiplied by ``depth_scale`` (required for it)."""
    import cv2

    if path.suffix.lower() == ".npy":
        try:
            d = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as e:
            return None, f"not a readable .npy array ({(str(e).splitlines() or ['empty file'])[0]})"
        if d.ndim == 3 and d.shape[2] == 1:
            d = d[..., 0]
        if d.ndim != 2 or not np.issubdtype(d.dtype, np.number):
            return None, f"depth array has shape {d.shape} and dtype {d.dtype}; (H, W) numbers in metres expected"
        d = d.astype(np.float32)  # metres already
    else:
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.stat().st_size else None
        if raw is None:
            return None, "not an image OpenCV can read (truncated or another format)"
        if raw.ndim != 2 or raw.dtype not in (np.uint16, np.float32, np.int32, np.uint8):
            return None, (f"depth image has {raw.shape[2] if raw.ndim == 3 else 1} channels and dtype {raw.dtype}; "
                          "a single-channel 16-bit image is expected")
        if raw.dtype == np.float32:
            d = raw
        else:
            if depth_scale is None:
                return None, "a 16-bit depth image needs --depth-scale (metres per unit, 0.001 for millimetres)"
            d = raw.astype(np.float32) * float(depth_scale)
    if d.size == 0 or min(d.shape) < 2:
        return None, f"depth image is {d.shape[1] if d.ndim > 1 else 0}x{d.shape[0]} pixels"
    if d.shape[0] * d.shape[1] > MAX_PIXELS:
        return None, f"depth image is {d.shape[1]}x{d.shape[0]} pixels, above the {MAX_PIXELS:,}-pixel limit"
    d = np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
    return d, ""


def _fit_depth(depth_m: np.ndarray, width: int, height: int) -> tuple[np.ndarray | None, str]:
    import cv2

    h, w = depth_m.shape
    if (w, h) == (width, height):
        return depth_m, ""
    if abs(w / h - width / height) > 0.01 * (width / height):
        return None, (f"depth is {w}x{h} but colour {width}x{height}: other aspect ratios cannot be registered by "
                      "scaling; register the depth to the colour camera first")
    return cv2.resize(depth_m, (width, height), interpolation=cv2.INTER_NEAREST), ""


def load_frame(pair: FilePair, intrinsics: CameraIntrinsics, T_base_camera: np.ndarray, depth_scale: float | None,
               camera: str = "overhead") -> tuple[Frame | None, str]:
    """``(Frame, "")`` of a file pair, or ``(None, reason)`` (the colour or depth file is unreadable, or
    the image's size is not the calibration's)."""
    rgb, why = read_color(pair.rgb)
    if rgb is None:
        return None, f"{pair.rgb.name}: {why}"
    h, w = rgb.shape[:2]
    if (w, h) != (intrinsics.width, intrinsics.height):
        return None, (f"{pair.rgb.name} is {w}x{h} but the camera file is for {intrinsics.width}x{intrinsics.height}; "
                      "use the calibration of this camera at this resolution")
    depth = None
    if pair.depth is not None:
        depth, why = read_depth(pair.depth, depth_scale)
        if depth is None:
            return None, f"{pair.depth.name}: {why}"
        depth, why = _fit_depth(depth, w, h)
        if depth is None:
            return None, f"{pair.depth.name}: {why}"
    return Frame(camera, rgb, depth, intrinsics, np.asarray(T_base_camera, float), 0.0,
                 {"file": str(pair.rgb), "depth_file": None if pair.depth is None else str(pair.depth)}), ""
