"""The empty bin's reference images: taken once at onboarding, compared with at every stop decision.

With a stager (the simulator) the parts are taken out of the scene for the shots
and put back after; on a real cell the bin must be empty when
:func:`capture_empty_reference` runs. The arm goes home first (out of a fixed
camera's view). The depth is the per-pixel median of a few frames.

On disk (one folder): ``<camera>.json`` (pose, intrinsics), ``<camera>_depth.npy``
(float32 metres), ``<camera>_rgb.png``.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_json_atomic, write_npy_atomic, write_png_atomic
from binpick.cell.interface import Cell, depth_intrinsics
from binpick.collect.stager import Stager
from binpick.errors import ConfigError, DatasetError
from binpick.geometry.camera import CameraIntrinsics
from binpick.perception.empty_bin import EmptyReference

__all__ = ["capture_empty_reference", "save_empty_reference", "load_empty_reference", "depth_cameras"]


def depth_cameras(cell: Cell) -> tuple[str, ...]:
    """The cell's fixed cameras with depth: what the empty-bin check can compare."""
    return tuple(c.name for c in cell.describe().cameras if c.has_depth and c.mount == "fixed")


def capture_empty_reference(cell: Cell, stager: Stager | None, cameras: Sequence[str] | None = None,
                            n_frames: int = 3) -> dict[str, EmptyReference]:
    """The empty bin seen by ``cameras`` (default: every fixed depth camera).

    With ``stager``, the parts are taken out of the scene and put back afterwards; without one the bin
    must be empty now (a real cell). Raises ConfigError when no camera has depth.
    """
    cams = tuple(cameras) if cameras is not None else depth_cameras(cell)
    if not cams:
        raise ConfigError("the empty-bin reference needs a fixed depth camera, and this cell has none; "
                          "add one to the cell, or run without an empty-bin check")
    state = stager.save_scene() if stager is not None else None
    try:
        if stager is not None:
            for pid in stager.part_ids():
                stager.remove_part(pid)
        cell.home()
        out = {}
        for cam in cams:
            frames = [cell.capture(cam) for _ in range(max(1, n_frames))]
            if frames[0].depth_m is None:
                raise ConfigError(f"camera {cam!r} gives no depth: the empty-bin reference compares depth images")
            stack = np.stack([np.nan_to_num(f.depth_m, nan=0.0) for f in frames])
            valid = stack > 0
            with warnings.catch_warnings():  # pixels with no depth in any frame: 0, said by valid.any
                warnings.simplefilter("ignore", RuntimeWarning)
                med = np.where(valid.any(0), np.nanmedian(np.where(valid, stack, np.nan), axis=0), 0.0)
            out[cam] = EmptyReference(cam, np.nan_to_num(med).astype(np.float32), depth_intrinsics(frames[0]),
                                      frames[0].T_base_camera.copy(), frames[0].rgb.copy())
        return out
    finally:
        if stager is not None and state is not None:
            stager.restore_scene(state)


def save_empty_reference(folder: Path, refs: dict[str, EmptyReference]) -> None:
    """Write each reference atomically into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for cam, ref in refs.items():
        write_npy_atomic(folder / f"{cam}_depth.npy", ref.depth_m.astype(np.float32))
        if ref.rgb is not None:
            write_png_atomic(folder / f"{cam}_rgb.png", ref.rgb)
        i = ref.intrinsics
        write_json_atomic(folder / f"{cam}.json", {
            "camera": cam, "T_base_camera": np.asarray(ref.T_base_camera).tolist(),
            "intrinsics": {"width": i.width, "height": i.height, "fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy,
                           "dist": list(i.dist)}})


def load_empty_reference(folder: Path) -> dict[str, EmptyReference]:
    """Every reference in ``folder``; DatasetError names a missing or unreadable file."""
    folder = Path(folder)
    out = {}
    for depth_path in sorted(folder.glob("*_depth.npy")):
        cam = depth_path.name[: -len("_depth.npy")]
        meta_path = folder / f"{cam}.json"
        try:
            meta = json.loads(meta_path.read_text())
            depth = np.load(depth_path, allow_pickle=False)
            intr = CameraIntrinsics(**{**meta["intrinsics"], "dist": tuple(meta["intrinsics"]["dist"])})
            T = np.asarray(meta["T_base_camera"], float).reshape(4, 4)
        except (OSError, KeyError, TypeError, ValueError) as e:
            raise DatasetError(f"empty-bin reference {meta_path} is unreadable ({e}): capture it again") from None
        rgb_path = folder / f"{cam}_rgb.png"
        bgr = cv2.imread(str(rgb_path), cv2.IMREAD_COLOR) if rgb_path.is_file() else None
        out[cam] = EmptyReference(cam, depth.astype(np.float32), intr, T, None if bgr is None else bgr[..., ::-1].copy())
    if not out:
        raise DatasetError(f"no empty-bin reference in {folder}: capture one (the empty bin, the arm at home)")
    return out

