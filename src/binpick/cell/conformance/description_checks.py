"""Conformance checks of what a cell says about itself.

The Cell protocol's members, ``camera_names``, and ``describe()``: the camera
models, the tool kind, the bin and the tray (boxes in the base frame, metres).
"""

from __future__ import annotations

import numpy as np

from binpick.cell.conformance.check import Run, require
from binpick.cell.conformance.poses import rigid_transform_problem
from binpick.cell.description import BinRegion, CameraModel, CellDescription
from binpick.cell.interface import Cell
from binpick.cell.protocol_only import CELL_MEMBERS
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["check_protocol", "check_camera_names", "check_describe", "check_describe_cameras", "check_describe_regions"]


def check_protocol(run: Run) -> str:
    missing = [m for m in CELL_MEMBERS if not hasattr(run.cell, m)]
    require(not missing and isinstance(run.cell, Cell), f"not a Cell: missing {', '.join(missing)}")
    return f"all {len(CELL_MEMBERS)} Cell members present"


def check_camera_names(run: Run) -> str:
    names = run.cell.camera_names
    require(isinstance(names, tuple), f"camera_names is a {type(names).__name__}, not a tuple")
    require(len(names) > 0, "camera_names is empty")
    require(all(isinstance(n, str) and n for n in names), f"camera_names has non-string or empty names: {names}")
    dup = sorted({n for n in names if names.count(n) > 1})
    require(not dup, f"camera_names repeats {', '.join(dup)}")
    return ", ".join(names)


def check_describe(run: Run) -> str:
    cell = run.cell
    desc = cell.describe()
    require(isinstance(desc, CellDescription), f"describe() returned a {type(desc).__name__}, not a CellDescription")
    names = tuple(c.name for c in desc.cameras)
    require(names == tuple(cell.camera_names),
            f"describe() cameras {names} are not camera_names {tuple(cell.camera_names)} (same order)")
    require(cell.tool_kind in ("suction", "jaw"), f"tool_kind is {cell.tool_kind!r}, not 'suction' or 'jaw'")
    require(desc.tool.kind == cell.tool_kind,
            f"describe().tool.kind {desc.tool.kind!r} differs from tool_kind {cell.tool_kind!r}")
    require(cell.describe().identity() == desc.identity(), "a second describe() differs from the first")
    return f"{len(names)} cameras in camera_names order, tool {desc.tool.kind}, constant"


def _camera_model_problems(c: CameraModel) -> list[str]:
    out = []
    i = c.intrinsics
    if not isinstance(i, CameraIntrinsics):
        return [f"{c.name}: intrinsics is a {type(i).__name__}, not CameraIntrinsics"]
    if not (0 <= i.cx < i.width and 0 <= i.cy < i.height):
        out.append(f"{c.name}: principal point ({i.cx:.1f}, {i.cy:.1f}) outside the {i.width}x{i.height} image")
    if c.mount not in ("fixed", "tool"):
        out.append(f"{c.name}: mount {c.mount!r} is not 'fixed' or 'tool'")
    why = rigid_transform_problem(c.T_mount_camera, f"{c.name}.T_mount_camera")
    if why:
        out.append(why)
    if not isinstance(c.has_depth, bool):
        out.append(f"{c.name}: has_depth is a {type(c.has_depth).__name__}, not a bool")
    if c.depth_intrinsics is not None and not (c.has_depth and isinstance(c.depth_intrinsics, CameraIntrinsics)):
        out.append(f"{c.name}: depth_intrinsics given for a camera without depth, or not CameraIntrinsics")
    return out


def check_describe_cameras(run: Run) -> str:
    cams = run.cell.describe().cameras
    problems = [p for c in cams for p in _camera_model_problems(c)]
    require(not problems, "; ".join(problems))
    return ", ".join(f"{c.name} {c.intrinsics.width}x{c.intrinsics.height} {c.mount}"
                     f"{' +depth' if c.has_depth else ''}" for c in cams)


def _region_problems(name: str, r: BinRegion) -> list[str]:
    vals = [*r.center_xy_m, *r.inner_size_m, r.floor_z_m, r.rim_z_m]
    if not np.all(np.isfinite(vals)):
        return [f"{name} has non-finite values"]
    out = []
    if min(r.inner_size_m) <= 0:
        out.append(f"{name}'s inner size {r.inner_size_m} is not positive")
    if r.rim_z_m <= r.floor_z_m:
        out.append(f"{name}'s rim {r.rim_z_m:.3f} m is not above its floor {r.floor_z_m:.3f} m")
    return out


def check_describe_regions(run: Run) -> str:
    desc = run.cell.describe()
    problems = _region_problems("bin", desc.bin) + _region_problems("tray", desc.tray)
    lo = np.maximum(desc.bin.lo_xy_m, desc.tray.lo_xy_m)
    hi = np.minimum(desc.bin.hi_xy_m, desc.tray.hi_xy_m)
    if np.all(lo < hi):
        problems.append("the bin's and the tray's insides overlap")
    require(not problems, "; ".join(problems))
    b, t = desc.bin, desc.tray
    return (f"bin {b.inner_size_m[0]:.3f}x{b.inner_size_m[1]:.3f} m at {b.center_xy_m}, "
            f"tray {t.inner_size_m[0]:.3f}x{t.inner_size_m[1]:.3f} m at {t.center_xy_m}")
