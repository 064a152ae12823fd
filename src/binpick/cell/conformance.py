"""The checklist every :class:`~binpick.cell.interface.Cell` implementation must pass.

``check_cell(cell)`` runs small checks through the Cell protocol and the cell's own
:class:`~binpick.cell.description.CellDescription` only (no simulator internals), so
the same list vets the MuJoCo cell and a hardware adapter:

* cameras: names, the description's camera models, every camera's frames (sizes,
  dtypes, depth in metres, intrinsics, pose, time stamp), unknown names;
* units: the clock under ``wait``;
* workspace: home inside the limits, refused moves (outside the reach box, below
  the safe height outside the low zones, through a wall) that leave the tool still,
  ``reachable_tool_pose``;
* the tool: suction (pump, pressure switch, a guarded move onto the bin floor) or
  jaw (open, close in free air), and the other tool's calls raising ConfigError.

With ``allow_motion=False`` the checks that move the arm or the fingers are skipped
(for a first look at a real cell). Afterwards the cell is left at home (when motion
is allowed) with the suction off or the jaws open.

Frames and units: base frame, metres, seconds; camera frames OpenCV.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass

import numpy as np

from binpick.cell.description import BinRegion, CameraModel, CellDescription
from binpick.cell.interface import Cell, Frame, depth_intrinsics
from binpick.cell.protocol_only import CELL_MEMBERS
from binpick.cell.workspace import WorkspaceLimits, segment_points
from binpick.errors import ConfigError, UnknownNameError, WorkspaceViolationError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import R_TOOL_DOWN, invert_T, make_T, rotation_angle_between

__all__ = ["CheckResult", "ConformanceReport", "check_cell", "check_names", "assert_conforms", "rigid_transform_problem"]

POSE_TOL_M = 0.001  # a camera pose or a still tool: within 1 mm …
POSE_TOL_DEG = 0.1  # … and 0.1°
RIGID_TOL = 1e-4  # orthonormality of a rotation block
DEPTH_RANGE_M = (0.05, 20.0)  # plausible non-zero depths: metres, not millimetres
MIN_VALID_DEPTH_FRACTION = 0.25
WAIT_TIMES_S = (0.1, 0.5)
JAW_OPENING_TOL_M = 0.003
GUARD_SPEED_M_S = 0.05
CLEARANCE_M = 0.05  # above the rim and the safe height, for moves over the bin


@dataclass(frozen=True)
class CheckResult:
    """One check: its ``name`` (e.g. ``capture[overhead]``), whether it ``passed``, and a one-line
    ``detail`` (what was measured, or why it failed). A ``skipped`` check counts as passed."""

    name: str
    passed: bool
    detail: str
    skipped: bool = False


@dataclass(frozen=True)
class ConformanceReport:
    """All checks of one ``check_cell`` run, in the order they ran."""

    cell: str
    results: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    def result(self, name: str) -> CheckResult:
        """The result of check ``name``; UnknownNameError lists the checks that ran."""
        for r in self.results:
            if r.name == name:
                return r
        raise UnknownNameError("conformance check", name, [r.name for r in self.results])

    def summary(self) -> str:
        """One line per check: ``PASS|FAIL|SKIP name: detail``."""
        def tag(r: CheckResult) -> str:
            return "SKIP" if r.skipped else "PASS" if r.passed else "FAIL"
        return "\n".join(f"{tag(r)} {r.name}: {r.detail}" for r in self.results)


class _CheckFailed(Exception):
    """Raised inside a check: its message is the check's detail."""


def _require(ok: object, message: str) -> None:
    if not ok:
        raise _CheckFailed(message)


@dataclass
class _Run:
    """State shared by the checks of one run (the home pose, once measured)."""

    cell: Cell
    floor_seals: bool | None
    time_tol_s: float
    home_pose: np.ndarray | None = None


@dataclass(frozen=True)
class _Check:
    name: str
    run: Callable[[_Run], str]
    moves: bool = False  # moves the arm or the fingers: skipped without allow_motion


# ------------------------------------------------------------------- geometry helpers
def rigid_transform_problem(T: object, name: str = "T") -> str | None:
    """Why ``T`` is not a proper rigid ``(4, 4)`` transform (finite, homogeneous, rotation with
    det +1), or None when it is one."""
    a = np.asarray(T)
    if a.shape != (4, 4):
        return f"{name} has shape {a.shape}, not (4, 4)"
    if not np.issubdtype(a.dtype, np.number) or not np.all(np.isfinite(a)):
        return f"{name} is not finite numbers"
    a = a.astype(float)
    if not np.allclose(a[3], (0.0, 0.0, 0.0, 1.0), atol=1e-9):
        return f"{name}'s last row is {a[3].tolist()}, not [0, 0, 0, 1]"
    R = a[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > RIGID_TOL:
        return f"{name}'s rotation is not orthonormal (|RᵀR − I| = {err:.1e})"
    if np.linalg.det(R) < 0:
        return f"{name}'s rotation is a reflection (det < 0)"
    return None


def _pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """``(millimetres, degrees)`` between two rigid transforms."""
    a, b = np.asarray(T_a, float), np.asarray(T_b, float)
    return (float(np.linalg.norm(a[:3, 3] - b[:3, 3]) * 1e3),
            float(np.degrees(rotation_angle_between(a[:3, :3], b[:3, :3]))))


def _pose_close(T_a: np.ndarray, T_b: np.ndarray) -> bool:
    mm, deg = _pose_error(T_a, T_b)
    return mm <= POSE_TOL_M * 1e3 and deg <= POSE_TOL_DEG


def _mm(width_m: float) -> str:
    """A width in millimetres, one decimal (no "-0.0")."""
    return f"{round(width_m * 1e3, 1) + 0.0:.1f} mm"


def _fmt_p(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in np.asarray(p, float)[:3]) + ") m"


def _down(p: np.ndarray) -> np.ndarray:
    """``(4, 4)`` tool pose at ``p`` (3,) pointing straight down."""
    return make_T(R_TOOL_DOWN, np.asarray(p, float))


def _allowed(ws: WorkspaceLimits, p: np.ndarray) -> bool:
    return bool(ws.allowed(np.asarray(p, float)[None])[0])


def _travel_z(desc: CellDescription, ws: WorkspaceLimits) -> float:
    """A height clear of the bin's and the tray's rims and above the safe height, metres."""
    return max(ws.low_z_m, desc.bin.rim_z_m, desc.tray.rim_z_m) + CLEARANCE_M


def _low_point(region: BinRegion, ws: WorkspaceLimits) -> np.ndarray:
    """``(3,)`` the middle of a box's inside: centre xy, halfway between floor and rim (and below the safe height)."""
    top = min(region.rim_z_m, ws.low_z_m)
    return np.array([*region.center_xy_m, region.floor_z_m + 0.5 * (top - region.floor_z_m)])


def _enter(cell: Cell, region: BinRegion, p_low: np.ndarray) -> None:
    """From anywhere above the rims: over the region's centre at travel height, then straight down to ``p_low``."""
    z = _travel_z(cell.describe(), cell.workspace)
    cell.move_tool(_down(np.r_[region.center_xy_m, z]))
    cell.move_tool(_down(p_low))


def _leave(cell: Cell, region: BinRegion) -> None:
    """Straight up to travel height over the region's centre, then home."""
    z = _travel_z(cell.describe(), cell.workspace)
    p = cell.tool_pose()[:3, 3]
    cell.move_tool(_down(np.r_[p[:2], z]))
    cell.home()


# ------------------------------------------------------------------- description checks
def _check_protocol(run: _Run) -> str:
    missing = [m for m in CELL_MEMBERS if not hasattr(run.cell, m)]
    _require(not missing and isinstance(run.cell, Cell), f"not a Cell: missing {', '.join(missing)}")
    return f"all {len(CELL_MEMBERS)} Cell members present"


def _check_camera_names(run: _Run) -> str:
    names = run.cell.camera_names
    _require(isinstance(names, tuple), f"camera_names is a {type(names).__name__}, not a tuple")
    _require(len(names) > 0, "camera_names is empty")
    _require(all(isinstance(n, str) and n for n in names), f"camera_names has non-string or empty names: {names}")
    dup = sorted({n for n in names if names.count(n) > 1})
    _require(not dup, f"camera_names repeats {', '.join(dup)}")
    return ", ".join(names)


def _check_describe(run: _Run) -> str:
    cell = run.cell
    desc = cell.describe()
    _require(isinstance(desc, CellDescription), f"describe() returned a {type(desc).__name__}, not a CellDescription")
    names = tuple(c.name for c in desc.cameras)
    _require(names == tuple(cell.camera_names),
             f"describe() cameras {names} are not camera_names {tuple(cell.camera_names)} (same order)")
    _require(cell.tool_kind in ("suction", "jaw"), f"tool_kind is {cell.tool_kind!r}, not 'suction' or 'jaw'")
    _require(desc.tool.kind == cell.tool_kind,
             f"describe().tool.kind {desc.tool.kind!r} differs from tool_kind {cell.tool_kind!r}")
    _require(cell.describe().identity() == desc.identity(), "a second describe() differs from the first")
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


def _check_describe_cameras(run: _Run) -> str:
    cams = run.cell.describe().cameras
    problems = [p for c in cams for p in _camera_model_problems(c)]
    _require(not problems, "; ".join(problems))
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


def _check_describe_regions(run: _Run) -> str:
    desc = run.cell.describe()
    problems = _region_problems("bin", desc.bin) + _region_problems("tray", desc.tray)
    lo = np.maximum(desc.bin.lo_xy_m, desc.tray.lo_xy_m)
    hi = np.minimum(desc.bin.hi_xy_m, desc.tray.hi_xy_m)
    if np.all(lo < hi):
        problems.append("the bin's and the tray's insides overlap")
    _require(not problems, "; ".join(problems))
    b, t = desc.bin, desc.tray
    return (f"bin {b.inner_size_m[0]:.3f}x{b.inner_size_m[1]:.3f} m at {b.center_xy_m}, "
            f"tray {t.inner_size_m[0]:.3f}x{t.inner_size_m[1]:.3f} m at {t.center_xy_m}")


# ------------------------------------------------------------------- camera checks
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
    mm, deg = _pose_error(f.T_base_camera, want)
    src = "T_mount_camera" if model.mount == "fixed" else "tool_pose() @ T_mount_camera"
    if mm > POSE_TOL_M * 1e3 or deg > POSE_TOL_DEG:
        return f"T_base_camera is {mm:.2f} mm / {deg:.3f}° from {src}", ""
    return None, f"pose within {mm:.2f} mm / {deg:.3f}° of {src}"


def _capture_check(camera: str) -> Callable[[_Run], str]:
    def check(run: _Run) -> str:
        cell = run.cell
        desc = cell.describe()
        model = desc.camera(camera)
        T_tool = np.asarray(cell.tool_pose(), float) if model.mount == "tool" else None
        t0 = cell.time_s()
        f = cell.capture(camera)
        t1 = cell.time_s()
        _require(isinstance(f, Frame), f"capture() returned a {type(f).__name__}, not a Frame")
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
        _require(not problems, "; ".join(problems))
        return f"rgb {f.rgb.shape[1]}x{f.rgb.shape[0]} uint8, {depth_note}, {pose_note}, stamp {f.stamp_s:.3f} s"
    return check


def _check_unknown_camera(run: _Run) -> str:
    name = "no_such_camera"
    while name in run.cell.camera_names:
        name += "_"
    try:
        run.cell.capture(name)
    except UnknownNameError as e:
        return f"capture({name!r}) raised UnknownNameError: {e}"
    except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
        raise _CheckFailed(f"capture({name!r}) raised {type(e).__name__} ({e}), not UnknownNameError") from e
    raise _CheckFailed(f"capture({name!r}) returned a frame instead of raising UnknownNameError")


# ------------------------------------------------------------------- clock and poses
def _check_wait(run: _Run) -> str:
    cell = run.cell
    got = []
    for s in WAIT_TIMES_S:
        T0, t0 = cell.tool_pose(), cell.time_s()
        cell.wait(s)
        dt = cell.time_s() - t0
        _require(abs(dt - s) <= run.time_tol_s,
                 f"wait({s}) advanced time_s() by {dt:.4f} s, not {s} s within {run.time_tol_s} s (seconds?)")
        mm, deg = _pose_error(T0, cell.tool_pose())
        _require(_pose_close(T0, cell.tool_pose()), f"the tool moved {mm:.2f} mm / {deg:.3f}° during wait({s})")
        got.append(f"wait({s}) → +{dt:.3f} s")
    return ", ".join(got) + ", tool still"


def _check_tool_pose(run: _Run) -> str:
    T = run.cell.tool_pose()
    why = rigid_transform_problem(T, "tool_pose()")
    _require(why is None, why or "")
    return f"rigid, at {_fmt_p(np.asarray(T)[:3, 3])}"


def _check_home(run: _Run) -> str:
    cell = run.cell
    cell.home()
    T = np.asarray(cell.tool_pose(), float)
    why = rigid_transform_problem(T, "tool_pose()")
    _require(why is None, why or "")
    _require(_allowed(cell.workspace, T[:3, 3]), f"home leaves the tool at {_fmt_p(T[:3, 3])}, outside the workspace")
    run.home_pose = T
    return f"home at {_fmt_p(T[:3, 3])}, inside the workspace"


def _check_reachable(run: _Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    T = _down(np.r_[desc.bin.center_xy_m, _travel_z(desc, ws)])
    _require(_allowed(ws, T[:3, 3]), f"the pose above the bin {_fmt_p(T[:3, 3])} is outside the workspace")
    notes = []
    for search in (True, False):
        r = cell.reachable_tool_pose(T.copy(), yaw_search=search)
        notes.append(f"yaw_search={search} → " + ("None" if r is None else _reachable_variant(T, r, search,
                                                                                               cell.tool_kind)))
    T_out = _down(np.r_[desc.bin.center_xy_m, ws.reach.hi[2] + 0.1])
    r = cell.reachable_tool_pose(T_out)
    _require(r is None, f"a pose above the reach box {_fmt_p(T_out[:3, 3])} gave a reachable variant, not None")
    return "above the bin: " + ", ".join(notes) + "; above the reach box → None"


def _reachable_variant(T: np.ndarray, r: object, search: bool, tool_kind: str) -> str:
    """Check a returned variant of T: rigid, same position and tool axis, turned only about it
    (a jaw by 0 or a half turn; not at all without ``search``); a note of its yaw."""
    why = rigid_transform_problem(r, "reachable_tool_pose()")
    _require(why is None, why or "")
    R = np.asarray(r, float)
    mm = float(np.linalg.norm(R[:3, 3] - T[:3, 3]) * 1e3)
    axis_deg = float(np.degrees(np.arccos(np.clip(R[:3, 2] @ T[:3, 2], -1.0, 1.0))))
    _require(mm <= POSE_TOL_M * 1e3 and axis_deg <= POSE_TOL_DEG,
             f"reachable_tool_pose() moved the pose {mm:.2f} mm / tilted its axis {axis_deg:.3f}°")
    yaw = float(np.degrees(rotation_angle_between(T[:3, :3], R[:3, :3])))
    if not search:
        _require(yaw <= POSE_TOL_DEG, f"yaw_search=False turned the pose by {yaw:.2f}°")
    elif tool_kind == "jaw":
        _require(min(yaw, abs(180.0 - yaw)) <= POSE_TOL_DEG, f"a jaw pose turned by {yaw:.2f}°, not 0° or 180°")
    return f"4x4 turned {yaw:.0f}°"


# ------------------------------------------------------------------- workspace checks
def _expect_refused(cell: Cell, T_target: np.ndarray, what: str) -> str:
    """Command ``T_target`` (the path breaks the limits): WorkspaceViolationError and no motion."""
    before = np.asarray(cell.tool_pose(), float)
    try:
        cell.move_tool(T_target)
    except WorkspaceViolationError as e:
        err: Exception | None = None
        message = str(e)
    except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
        err, message = e, ""
    else:
        raise _CheckFailed(f"move_tool to {what} {_fmt_p(T_target[:3, 3])} did not raise WorkspaceViolationError")
    mm, deg = _pose_error(before, cell.tool_pose())
    _require(err is None, f"move_tool to {what} raised {type(err).__name__} ({err}), not WorkspaceViolationError")
    _require(mm <= POSE_TOL_M * 1e3 and deg <= POSE_TOL_DEG,
             f"move_tool to {what} raised WorkspaceViolationError but the tool moved {mm:.1f} mm / {deg:.2f}°")
    return f"refused, tool still ({mm:.2f} mm): {message}"


def _below_safe_height_target(desc: CellDescription, ws: WorkspaceLimits) -> np.ndarray:
    """``(3,)`` a point in the reach box, below the safe height and the bin's rim, just outside the bin's walls."""
    b = desc.bin
    z = min(ws.low_z_m, b.rim_z_m) - 0.02
    cx, cy = b.center_xy_m
    (x0, y0), (x1, y1) = b.lo_xy_m - CLEARANCE_M, b.hi_xy_m + CLEARANCE_M
    for p in ([x1, cy, z], [x0, cy, z], [cx, y0, z], [cx, y1, z]):
        p = np.asarray(p, float)
        if ws.reach.contains(p)[0] and not _allowed(ws, p):
            return p
    raise _CheckFailed("found no point in the reach box below the safe height just outside the bin")


def _check_refuse_low(run: _Run) -> str:
    cell = run.cell
    p = _below_safe_height_target(cell.describe(), cell.workspace)
    return _expect_refused(cell, _down(p), "below the safe height outside the low zones")


def _check_refuse_reach(run: _Run) -> str:
    cell = run.cell
    ws = cell.workspace
    p = np.asarray(cell.tool_pose(), float)[:3, 3].copy()
    p[2] = ws.reach.hi[2] + 0.05
    _require(not ws.reach.contains(p)[0], f"{_fmt_p(p)} is not outside the reach box")
    return _expect_refused(cell, _down(p), "above the reach box")


def _check_refuse_wall(run: _Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    p_bin, p_tray = _low_point(desc.bin, ws), _low_point(desc.tray, ws)
    _require(_allowed(ws, p_bin) and _allowed(ws, p_tray),
             f"the points inside the bin {_fmt_p(p_bin)} and the tray {_fmt_p(p_tray)} are not both allowed")
    _require(ws.violation(segment_points(p_bin, p_tray)) is not None,
             "the workspace lets a straight line from inside the bin to inside the tray pass below the rims")
    _enter(cell, desc.bin, p_bin)
    detail = _expect_refused(cell, _down(p_tray), "inside the tray through the walls")
    _leave(cell, desc.bin)
    return f"from {_fmt_p(p_bin)}: {detail}"


# ------------------------------------------------------------------- tool checks
def _expect_config_errors(cell: Cell, calls: dict[str, Callable[[], object]]) -> str:
    wrong = []
    for name, call in calls.items():
        try:
            call()
        except ConfigError:
            continue
        except Exception as e:  # noqa: BLE001 — the wrong error is this check's failure
            wrong.append(f"{name} raised {type(e).__name__}")
            continue
        wrong.append(f"{name} did not raise")
    _require(not wrong, f"{cell.tool_kind} tool, calls for the other tool must raise ConfigError: " + "; ".join(wrong))
    return f"ConfigError from {', '.join(calls)}"


def _check_suction_free_air(run: _Run) -> str:
    cell = run.cell
    cell.set_suction(False)
    _require(not cell.vacuum_sealed(), "vacuum_sealed() is not False with the pump off")
    cell.set_suction(True)
    cell.wait(0.2)
    sealed = bool(cell.vacuum_sealed())
    cell.set_suction(False)
    _require(not sealed, "vacuum_sealed() is not False in free air with the pump on")
    return "unsealed with the pump off and in free air with it on"


def _check_suction_off_idempotent(run: _Run) -> str:
    cell = run.cell
    for _ in range(2):
        cell.set_suction(False)
        _require(not cell.vacuum_sealed(), "vacuum_sealed() is not False after set_suction(False)")
    return "set_suction(False) twice: no error, unsealed"


def _check_suction_refuses_jaw_calls(run: _Run) -> str:
    cell = run.cell
    T = np.asarray(cell.tool_pose(), float)
    return _expect_config_errors(cell, {
        "set_jaw_opening": lambda: cell.set_jaw_opening(0.01), "open_jaws": cell.open_jaws,
        "close_jaws": cell.close_jaws, "jaw_opening_m": cell.jaw_opening_m, "grip_held": cell.grip_held,
        "move_tool_until_contact": lambda: cell.move_tool_until_contact(T.copy()),
    })


def _floor_target_z(b: BinRegion, ws: WorkspaceLimits) -> float:
    """The lowest of 3 mm into the floor, 1 mm into it, or on it that the workspace allows at the bin's centre."""
    for dz in (-0.003, -0.001, 0.0):
        if _allowed(ws, np.r_[b.center_xy_m, b.floor_z_m + dz]):
            return b.floor_z_m + dz
    raise _CheckFailed(f"the workspace does not let the tool reach the bin floor (z = {b.floor_z_m:.3f} m) "
                       "at the bin's centre")


def _check_suction_floor(run: _Run) -> str:
    cell = run.cell
    desc, ws = cell.describe(), cell.workspace
    b = desc.bin
    z_goal = _floor_target_z(b, ws)
    cell.set_suction(False)
    _enter(cell, b, np.r_[b.center_xy_m, b.floor_z_m + min(0.03, 0.5 * (b.rim_z_m - b.floor_z_m))])
    cell.set_suction(True)
    returned = bool(cell.move_tool_until_sealed(_down(np.r_[b.center_xy_m, z_goal]), GUARD_SPEED_M_S))
    sealed, z = bool(cell.vacuum_sealed()), float(cell.tool_pose()[2, 3])
    cell.set_suction(False)
    released = bool(cell.vacuum_sealed())
    _leave(cell, b)
    _require(returned == sealed, f"move_tool_until_sealed returned {returned!r} but vacuum_sealed() reads {sealed!r}")
    _require(not released, "vacuum_sealed() still reads True after set_suction(False)")
    if sealed:
        _require(z <= b.rim_z_m, f"sealed at z = {z:.3f} m, above the bin's rim")
        where = "on the floor" if z <= b.floor_z_m + 0.006 else "above the floor (on something in the bin?)"
        return f"stopped sealed {where} at z = {z:.4f} m (floor {b.floor_z_m:.3f} m); released: unsealed"
    _require(run.floor_seals is not True, f"did not seal on the bin floor (stopped at z = {z:.4f} m)")
    _require(abs(z - max(z_goal, b.floor_z_m)) <= 0.005,
             f"the unsealed guarded move ended at z = {z:.4f} m, not on the floor ({b.floor_z_m:.3f} m)")
    return (f"reached the floor at z = {z:.4f} m unsealed: this cell's switch does not read sealed on the bare "
            "floor; released: unsealed")


def _jaw_param(desc: CellDescription, key: str, default: float | None = None) -> float:
    v = desc.tool.params.get(key, default)
    _require(v is not None, f"describe().tool.params has no {key}")
    return float(v)


def _check_jaw_open(run: _Run) -> str:
    cell = run.cell
    w_max = _jaw_param(cell.describe(), "jaw_max_opening_m")
    cell.open_jaws()
    w = float(cell.jaw_opening_m())
    _require(abs(w - w_max) <= JAW_OPENING_TOL_M,
             f"open_jaws() gives jaw_opening_m() = {_mm(w)}, not the described {_mm(w_max)}")
    return f"open: {_mm(w)} (max {_mm(w_max)})"


def _check_jaw_close(run: _Run) -> str:
    cell = run.cell
    w_min = _jaw_param(cell.describe(), "jaw_min_opening_m", 0.0)
    cell.close_jaws()
    w, held = float(cell.jaw_opening_m()), bool(cell.grip_held())
    cell.open_jaws()
    _require(w <= w_min + JAW_OPENING_TOL_M,
             f"close_jaws() in free air leaves {_mm(w)} open (closed is {_mm(w_min)})")
    _require(not held, "grip_held() is not False with the jaws shut on nothing")
    return f"closed in free air: {_mm(w)}, grip_held() False"


def _check_jaw_refuses_suction_calls(run: _Run) -> str:
    cell = run.cell
    T = np.asarray(cell.tool_pose(), float)
    return _expect_config_errors(cell, {
        "set_suction(True)": lambda: cell.set_suction(True), "set_suction(False)": lambda: cell.set_suction(False),
        "vacuum_sealed": cell.vacuum_sealed,
        "move_tool_until_sealed": lambda: cell.move_tool_until_sealed(T.copy()),
    })


# ------------------------------------------------------------------- rest
def _rest(cell: Cell, allow_motion: bool) -> list[str]:
    """Suction off or jaws open, then home (with motion); what failed, if anything."""
    steps: list[tuple[str, Callable[[], object]]] = []
    if cell.tool_kind == "suction":
        steps.append(("set_suction(False)", lambda: cell.set_suction(False)))
    elif allow_motion:
        steps.append(("open_jaws()", cell.open_jaws))
    if allow_motion:
        steps.append(("home()", cell.home))
    failed = []
    for name, step in steps:
        try:
            step()
        except Exception as e:  # noqa: BLE001 — reported, the run goes on
            failed.append(f"{name} raised {type(e).__name__}: {e}")
    return failed


def _check_final_state(run: _Run, allow_motion: bool) -> str:
    cell = run.cell
    failed = _rest(cell, allow_motion)
    _require(not failed, "leaving the cell at rest: " + "; ".join(failed))
    notes = []
    if cell.tool_kind == "suction":
        _require(not cell.vacuum_sealed(), "vacuum_sealed() is True at the end")
        notes.append("suction off")
    elif allow_motion:
        w, w_max = float(cell.jaw_opening_m()), _jaw_param(cell.describe(), "jaw_max_opening_m")
        _require(abs(w - w_max) <= JAW_OPENING_TOL_M, f"jaws {_mm(w)} open at the end, not fully open")
        notes.append("jaws open")
    if allow_motion and run.home_pose is not None:
        mm, deg = _pose_error(run.home_pose, cell.tool_pose())
        _require(_pose_close(run.home_pose, cell.tool_pose()),
                 f"the tool ends {mm:.1f} mm / {deg:.2f}° from the home pose")
        notes.append("at home")
    return ", ".join(notes) or "nothing to restore"


# ------------------------------------------------------------------- the list
def _checklist(cell: Cell) -> list[_Check]:
    cams = [_Check(f"capture[{n}]", _capture_check(n)) for n in _safe_camera_names(cell)]
    common = [
        _Check("protocol", _check_protocol),
        _Check("camera_names", _check_camera_names),
        _Check("describe", _check_describe),
        _Check("describe.cameras", _check_describe_cameras),
        _Check("describe.regions", _check_describe_regions),
        _Check("home.inside_workspace", _check_home, moves=True),
        _Check("tool_pose.rigid", _check_tool_pose),
        *cams,
        _Check("capture.unknown_camera", _check_unknown_camera),
        _Check("time.wait", _check_wait),
        _Check("reachable_tool_pose", _check_reachable),
        _Check("workspace.refuse_below_safe_height", _check_refuse_low, moves=True),
        _Check("workspace.refuse_outside_reach", _check_refuse_reach, moves=True),
        _Check("workspace.refuse_through_wall", _check_refuse_wall, moves=True),
    ]
    if _safe_tool_kind(cell) == "jaw":
        tool = [
            _Check("jaw.open", _check_jaw_open, moves=True),
            _Check("jaw.close_free_air", _check_jaw_close, moves=True),
            _Check("jaw.suction_calls_refused", _check_jaw_refuses_suction_calls),
        ]
    else:
        tool = [
            _Check("suction.free_air", _check_suction_free_air),
            _Check("suction.off_idempotent", _check_suction_off_idempotent),
            _Check("suction.jaw_calls_refused", _check_suction_refuses_jaw_calls),
            _Check("suction.guarded_floor_seal", _check_suction_floor, moves=True),
        ]
    return common + tool


def _safe_camera_names(cell: Cell) -> tuple[str, ...]:
    try:
        return tuple(str(n) for n in cell.camera_names)
    except Exception:  # noqa: BLE001 — the camera_names check reports it
        return ()


def _safe_tool_kind(cell: Cell) -> str:
    try:
        return str(cell.tool_kind)
    except Exception:  # noqa: BLE001 — the describe check reports it
        return "suction"


def check_names(cell: Cell) -> tuple[str, ...]:
    """The names of the checks ``check_cell`` runs on ``cell``, in order (``final_state`` last)."""
    return tuple(c.name for c in _checklist(cell)) + ("final_state",)


def check_cell(cell: Cell, *, allow_motion: bool = True, only: Collection[str] | None = None,
               floor_seals: bool | None = None, time_tol_s: float = 0.05) -> ConformanceReport:
    """Run the conformance checklist on ``cell``.

    Args:
        cell: the cell; its tool should be in free air at home (nothing held).
        allow_motion: run the checks that move the arm or the fingers.
        only: run just these checks (names from :func:`check_names`); ``final_state`` always runs.
        floor_seals: whether the cup must read sealed on the bare bin floor: True requires it, False or
            None (the default) accept a cell whose switch reads sealed only on parts.
        time_tol_s: how far ``wait(s)`` may miss ``s`` seconds (about a control period).

    Returns:
        One :class:`CheckResult` per check. A failed check that moved the arm is followed by an
        attempt to bring the cell back to rest (suction off, home).
    """
    checks = _checklist(cell)
    if only is not None:
        names = set(check_names(cell))
        for n in only:
            if n not in names:
                raise UnknownNameError("conformance check", n, names)
        checks = [c for c in checks if c.name in only]
    run = _Run(cell, floor_seals, time_tol_s)
    results = [_run_check(run, c, allow_motion) for c in checks]
    results.append(_run_check(run, _Check("final_state", lambda r: _check_final_state(r, allow_motion)), True))
    return ConformanceReport(type(cell).__name__, tuple(results))


def _run_check(run: _Run, check: _Check, allow_motion: bool) -> CheckResult:
    if check.moves and not allow_motion:
        return CheckResult(check.name, True, "skipped: moves the arm or the fingers (allow_motion=False)", True)
    try:
        return CheckResult(check.name, True, check.run(run))
    except _CheckFailed as e:
        detail = str(e)
    except Exception as e:  # noqa: BLE001 — an unexpected error is this check's failure
        detail = f"raised {type(e).__name__}: {e}"
    if check.moves and check.name != "final_state":
        failed = _rest(run.cell, allow_motion)
        detail += f" (recovery: {'; '.join(failed)})" if failed else ""
    return CheckResult(check.name, False, detail.replace("\n", " "))


def assert_conforms(cell: Cell, **kwargs: object) -> ConformanceReport:
    """``check_cell(cell, **kwargs)``; AssertionError listing every failed check (name: detail)."""
    report = check_cell(cell, **kwargs)  # type: ignore[arg-type]
    if not report.passed:
        lines = "\n".join(f"  {r.name}: {r.detail}" for r in report.failures)
        raise AssertionError(f"{report.cell} fails {len(report.failures)} of {len(report.results)} "
                             f"conformance checks:\n{lines}")
    return report
