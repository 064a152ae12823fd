"""Conformance checks of every camera's frames against the cell's description.

RGB ``(H, W, 3)`` uint8 of the described size; depth ``(H, W)`` float32 metres in the
depth sensor's own pixels (holes 0, plausible values, the bin floor where a fixed
camera sees it); the intrinsics; ``T_base_camera`` rigid and where the description
puts it (fixed, or on the tool); the time stamp; and an unknown camera's
UnknownNameError. Camera frames follow OpenCV.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.conformance.check import CheckFailed, Run, require
from binpick.cell.conformance.poses import POSE_TOL_DEG, POSE_TOL_M, pose_error, rigid_transform_problem
from binpick.cell.description import CameraModel, CellDescription
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.errors import UnknownNameError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T

__all__ = ["DEPTH_RANGE_M", "MIN_VALID_DEPTH_FRACTION", "capture_check", "check_unknown_camera"]

DEPTH_RANGE_M = (0.05, 20.0)  # plausible non-zero depths: metres, not millimetres
MIN_VALID_DEPTH_FRACTION = 0.25


def _rgb_problems(f: Frame, intr: CameraIntrinsics) -> list[str]:
    rgb = f.rgb
    if not isinstance(rgb, np.ndarray):
        return [f"rgb is a {type(rgb).__name__}, not an ndarray"]
    want = (intr.height, intr.width, 3)
    out = []
    if rgb.shape != want:
        out.append(f"rgb shape {rgb.shape} is not {want} (the described intrinsics' size)")
    if rgb.dtype != np.uint8:
        out.append(f"rgb dtype {rgb.dtype} is not uint8")
    return out


def _depth_problems(f: Frame, model: CameraModel, desc: CellDescription) -> tuple[list[str], str]:
    """Problems of ``f.depth_m`` and a short note of what it holds."""
    d = f.depth_m
    if not model.has_depth:
        return ([] if d is None else ["depth_m is given for a camera the description says has no depth"]), "no depth"
    if not isinstance(d, np.ndarray):
        return [f"depth_m is {type(d).__name__}, not an ndarray, for a depth camera"], ""
    di = depth_intrinsics(f)
    want_di = model.depth_intrinsics or model.intrinsics
    out = []
    if di != want_di:
        out.append("the frame's depth intrinsics differ from the description's")
    if d.shape != (di.height, di.width):
        out.append(f"depth_m shape {d.shape} is not {(di.height, di.width)} (depth_intrinsics(frame))")
    if d.dtype != np.float32:
        out.append(f"depth_m dtype {d.dtype} is not float32")
    if not np.all(np.isfinite(d)):
        return out + ["depth_m has non-finite values (holes must be 0)"], ""
    if (d < 0).any():
        out.append(f"depth_m has negative values (min {float(d.min()):.3f})")
    valid = d[d > 0]
    frac = valid.size / max(1, d.size)
    if frac < MIN_VALID_DEPTH_FRACTION:
        return out + [f"only {100 * frac:.0f} % of depth pixels are non-zero"], ""
    lo, hi = DEPTH_RANGE_M
    if valid.min() < lo or valid.max() > hi:
        out.append(f"depth values {float(valid.min()):.3f}..{float(valid.max()):.3f} leave the plausible "
                   f"{lo}..{hi} m (millimetres instead of metres?)")
    note = f"depth {d.shape[1]}x{d.shape[0]} median {float(np.median(valid)):.3f} m"
    if not out and model.mount == "fixed":
        why, floor_note = _floor_depth_problem(f, desc)
        out += [why] if why else []
        note += floor_note
    return out, note


def _floor_depth_problem(f: Frame, desc: CellDescription) -> tuple[str | None, str]:
    """The depth at the bin floor's centre, where a fixed camera sees it, must lie between the floor's
    distance along the optical axis and the rim's (something in the bin), within 2 cm / 5 cm."""
    b = desc.bin
    P = (invert_T(f.T_base_camera) @ np.r_[b.center_xy_m, b.floor_z_m, 1.0])[:3]
    di = depth_intrinsics(f)
    uv = project_points(P[None], di)[0]
    r = 2
    if not np.all(np.isfinite(uv)) or not (r <= uv[0] < di.width - r and r <= uv[1] < di.height - r):
        return None, ", bin floor out of view"
    u, v = np.round(uv).astype(int)
    win = f.depth_m[v - r : v + r + 1, u - r : u + r + 1]
    win = win[win > 0]
    if win.size == 0:
        return "no depth at the bin floor's centre", ""
    z = float(np.median(win))
    lo, hi = P[2] - (b.rim_z_m - b.floor_z_m) - 0.05, P[2] + 0.02
    if not lo <= z <= hi:
        return (f"depth at the bin floor's centre is {z:.3f} m, the floor lies {P[2]:.3f} m along the optical axis "
                "(wrong scale or pose?)"), ""
    return None, f", bin floor {z:.3f} m (expected {P[2]:.3f})"


def _pose_problem(f: Frame, model: CameraModel, T_base_tool: np.ndarray | None) -> tuple[str | None, str]:
    why = rigid_transform_problem(f.T_base_camera, "T_base_camera")
    if why:
        return why, ""
    T_mount = np.asarray(model.T_mount_camera, float)
    want = T_mount if model.mount == "fixed" else T_base_tool @ T_mount
    mm, deg = pose_error(f.T_base_camera, want)
    src = "T_mount_camera" if model.mount == "fixed" else "tool_pose() @ T_mount_camera"
    if mm > POSE_TOL_M * 1e3 or deg > POSE_TOL_DEG:
        return f"T_base_camera is {mm:.2f} mm / {deg:.3f}° from {src}", ""
    return None, f"pose within {mm:.2f} mm / {deg:.3f}° of {src}"


def capture_check(camera: str) -> Callable[[Run], str]:
    def check(run: Run) -> str:
        cell = run.cell
        desc = cell.describe()
        model = desc.camera(camera)
        T_tool = np.asarray(cell.tool_pose(), float) if model.mount == "tool" else None
        t0 = cell.time_s()
        f = cell.capture(camera)
        t1 = cell.time_s()
        require(isinstance(f, Frame), f"capture() returned a {type(f).__name__}, not a Frame")
        problems = [] if f.camera == camera else [f"frame.camera is {f.camera!r}, not {camera!r}"]
        problems += _rgb_problems(f, model.intrinsics)
        if f.intrinsics != model.intrinsics:
            problems.append("frame.intrinsics differ from the description's")
        depth_problems, depth_note = _depth_problems(f, model, desc)
        problems += depth_problems
        pose_why, pose_note = _pose_problem(f, model, T_tool)
        problems += [pose_why] if pose_why else []
        if not t0 - 1e-9 <= f.stamp_s <= t1 + 1e-9:
            problems.append(f"stamp_s {f.stamp_s:.3f} s is not the cell's time at capture ({t0:.3f}..{t1:.3f} s)")
        require(not problems, "; ".join(problems))
        return f"rgb {f.rgb.shape[1]}x{f.rgb.shape[0]} uint8, {depth_note}, {pose_note}, stamp {f.stamp_s:.3f} s"
    return check


def check_unknown_camera(run: Run) -> str:
    name = "no_such_camera"
    while name in run.cell.camera_names:
        name += "_"
    try:
        run.cell.capture(name)
    except UnknownNameError as e:
        return f"capture({name!r}) raised UnknownNameError: {e}"
    except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
        raise CheckFailed(f"capture({name!r}) raised {type(e).__name__} ({e}), not UnknownNameError") from e
    raise CheckFailed(f"capture({name!r}) returned a frame instead of raising UnknownNameError")
