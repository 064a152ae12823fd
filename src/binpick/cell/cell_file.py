"""``cell.yaml``: one file that describes a set-up, read by the simulated cell and by hardware adapters alike.

Example (paths are relative to the file; lengths in metres)::

    cameras:
      overhead:   {driver: sim, intrinsics: overhead.yaml, pose: overhead.pose.yaml, mount: fixed}
      wrist_left: {driver: sim, intrinsics: wrist_left.yaml, pose: wrist_left.pose.yaml, mount: tool}
    robot:
      driver: sim
      home_joints_rad: [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]   # optional
      workspace: {lo_m: [0.2, -0.5, 0.0], hi_m: [0.9, 0.5, 0.8]} # optional: intersected with the cell's own
    tool: {kind: suction}            # and the tool's sizes, e.g. cup_radius_m: 0.015
    parts: [cuboid]                  # built-in names or mesh paths
    bin:  {center_xy_m: [0.5, 0.0], inner_size_m: [0.36, 0.26], floor_z_m: 0.02, rim_z_m: 0.14}  # hardware
    tray: {center_xy_m: [0.0, 0.45], inner_size_m: [0.3, 0.2], floor_z_m: 0.01, rim_z_m: 0.06}   # hardware

Hardware drivers (:mod:`binpick.wiring.hardware`) take their own keys beside these: a camera's ``device``
(OpenCV index, URL or video file), ``serial`` (RealSense), ``path`` (a folder of recorded frames),
``width_px``, ``height_px``, ``fps``, ``flush``; the robot's ``host`` and the other fields of
:class:`binpick.cell.hardware.ur_robot.URConfig`. The simulated cell has its own bin and tray.

Every section is optional. A camera's ``intrinsics`` is the OpenCV YAML of ``binpick calibrate camera``,
its ``pose`` the ``T_base_camera`` (``mount: fixed``) or ``T_tool_camera`` (``mount: tool``) of
``binpick calibrate handeye``; a camera without them keeps the driver's own model.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from binpick.cell.camera_files import read_intrinsics, read_pose
from binpick.cell.description import BinRegion, CameraModel
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["CameraEntry", "RobotEntry", "CellFile", "load_cell_file", "cell_file_text", "calibrated_models"]

MOUNTS = ("fixed", "tool")
SECTIONS = ("cameras", "robot", "tool", "parts", "bin", "tray")
CAMERA_KEYS = ("driver", "intrinsics", "pose", "mount")
CAMERA_DRIVER_KEYS = ("device", "serial", "path", "width_px", "height_px", "fps", "flush")
REGION_KEYS = ("center_xy_m", "inner_size_m", "floor_z_m", "rim_z_m")


@dataclass(frozen=True)
class CameraEntry:
    """One camera of ``cell.yaml``: its driver and calibration files (absolute paths, or None)."""

    name: str
    driver: str = "sim"
    intrinsics: Path | None = None
    pose: Path | None = None
    mount: str | None = None  # "fixed" or "tool"; None: the driver's
    settings: Mapping[str, object] = field(default_factory=dict)  # the driver's own keys


@dataclass(frozen=True)
class RobotEntry:
    """The robot of ``cell.yaml``: driver, optional home joints (radians) and workspace box (metres)."""

    driver: str = "sim"
    home_joints_rad: tuple[float, ...] | None = None
    workspace_lo_m: tuple[float, float, float] | None = None
    workspace_hi_m: tuple[float, float, float] | None = None
    settings: Mapping[str, object] = field(default_factory=dict)  # the driver's own keys (host, speeds, I/O)


@dataclass(frozen=True)
class CellFile:
    """A parsed ``cell.yaml``."""

    path: Path
    cameras: tuple[CameraEntry, ...] = ()
    robot: RobotEntry = field(default_factory=RobotEntry)
    tool: Mapping[str, object] = field(default_factory=dict)
    parts: tuple[str, ...] = ()
    bin: BinRegion | None = None
    tray: BinRegion | None = None

    def camera(self, name: str) -> CameraEntry | None:
        return next((c for c in self.cameras if c.name == name), None)


def _fail(path: Path, what: str) -> ConfigError:
    return ConfigError(f"cell file {path}: {what}")


def _vec3(path: Path, v: object, key: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).ravel() if isinstance(v, list | tuple) else np.array([])
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise _fail(path, f"robot.workspace.{key} must be three numbers in metres, e.g. [0.2, -0.5, 0.0]")
    return (float(a[0]), float(a[1]), float(a[2]))


def _camera(path: Path, name: str, spec: object) -> CameraEntry:
    if not isinstance(spec, Mapping):
        raise _fail(path, f"cameras.{name} must be a mapping with driver, intrinsics, pose, mount")
    unknown = sorted(set(spec) - set(CAMERA_KEYS) - set(CAMERA_DRIVER_KEYS))
    if unknown:
        raise UnknownNameError(f"key of cameras.{name} in {path}", unknown[0], CAMERA_KEYS + CAMERA_DRIVER_KEYS)
    mount = spec.get("mount")
    if mount is not None and mount not in MOUNTS:
        raise UnknownNameError(f"mount of camera {name} in {path}", str(mount), MOUNTS)

    def rel(key: str) -> Path | None:
        v = spec.get(key)
        return None if v is None else (path.parent / str(v)).resolve()

    settings = {k: spec[k] for k in CAMERA_DRIVER_KEYS if k in spec}
    if isinstance(settings.get("path"), str):
        settings["path"] = str((path.parent / str(settings["path"])).resolve())
    if isinstance(settings.get("device"), str) and not str(settings["device"]).isdigit() \
            and "://" not in str(settings["device"]):
        settings["device"] = str((path.parent / str(settings["device"])).resolve())
    return CameraEntry(str(name), str(spec.get("driver", "sim")), rel("intrinsics"), rel("pose"), mount, settings)


def _region(path: Path, name: str, spec: object) -> BinRegion | None:
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise _fail(path, f"{name} must be a mapping of {', '.join(REGION_KEYS)} (metres)")
    unknown = sorted(set(spec) - set(REGION_KEYS))
    if unknown:
        raise UnknownNameError(f"key of {name} in {path}", unknown[0], REGION_KEYS)
    missing = [k for k in REGION_KEYS if k not in spec]
    if missing:
        raise _fail(path, f"{name} needs {', '.join(missing)} (metres)")
    try:
        c = np.asarray(spec["center_xy_m"], float).reshape(2)
        size = np.asarray(spec["inner_size_m"], float).reshape(2)
        floor, rim = float(spec["floor_z_m"]), float(spec["rim_z_m"])
    except (TypeError, ValueError):
        raise _fail(path, f"{name}: center_xy_m and inner_size_m are two numbers, floor_z_m and rim_z_m one "
                          "(metres)") from None
    if not (np.all(np.isfinite(np.r_[c, size, floor, rim])) and np.all(size > 0) and rim > floor):
        raise _fail(path, f"{name}: sizes must be positive and rim_z_m above floor_z_m")
    return BinRegion((float(c[0]), float(c[1])), (float(size[0]), float(size[1])), floor, rim)


def load_cell_file(path: str | os.PathLike) -> CellFile:
    """Parse ``cell.yaml`` (see the module docstring); ConfigError names the bad key and the fix."""
    import yaml

    path = Path(path).resolve()
    if not path.is_file():
        raise ConfigError(f"cell file {path} does not exist; write one (its keys are in binpick.cell.cell_file) or use the simulated cell")
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise _fail(path, f"not valid YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(doc, Mapping):
        raise _fail(path, f"must be a mapping of {', '.join(SECTIONS)}")
    unknown = sorted(set(doc) - set(SECTIONS))
    if unknown:
        raise UnknownNameError(f"section of {path}", str(unknown[0]), SECTIONS)
    cams = doc.get("cameras") or {}
    if not isinstance(cams, Mapping):
        raise _fail(path, "cameras must map camera names to their files")
    robot = doc.get("robot") or {}
    if not isinstance(robot, Mapping):
        raise _fail(path, "robot must be a mapping (driver, home_joints_rad, workspace)")
    ws = robot.get("workspace") or {}
    if not isinstance(ws, Mapping):
        raise _fail(path, "robot.workspace must be a mapping of lo_m and hi_m (metres)")
    home = robot.get("home_joints_rad")
    if home is not None:
        h = np.asarray(home, dtype=float).ravel() if isinstance(home, list | tuple) and all(
            isinstance(v, int | float) for v in home) else np.array([np.nan])
        if not np.all(np.isfinite(h)) or h.size == 0:
            raise _fail(path, "robot.home_joints_rad must be a list of joint positions in radians")
    tool = doc.get("tool") or {}
    if not isinstance(tool, Mapping):
        raise _fail(path, "tool must be a mapping, e.g. {kind: suction}")
    parts = doc.get("parts") or []
    if isinstance(parts, str):
        parts = [parts]
    return CellFile(
        path,
        tuple(_camera(path, n, s) for n, s in cams.items()),
        RobotEntry(str(robot.get("driver", "sim")),
                   None if home is None else tuple(float(v) for v in home),
                   _vec3(path, ws["lo_m"], "lo_m") if "lo_m" in ws else None,
                   _vec3(path, ws["hi_m"], "hi_m") if "hi_m" in ws else None,
                   {k: v for k, v in robot.items() if k not in ("driver", "home_joints_rad", "workspace")}),
        dict(tool),
        tuple(str((path.parent / p).resolve()) if ("/" in str(p) or str(p).endswith((".stl", ".obj", ".ply")))
              else str(p) for p in parts),
        _region(path, "bin", doc.get("bin")),
        _region(path, "tray", doc.get("tray")),
    )


def cell_file_text(cameras: Mapping[str, Mapping[str, str]], extra: Mapping[str, object] | None = None) -> str:
    """YAML text of a cell file with ``cameras`` (name → {driver, intrinsics, pose, mount}) and ``extra``
    sections."""
    import yaml

    return yaml.safe_dump({"cameras": {k: dict(v) for k, v in cameras.items()}, **dict(extra or {})},
                          sort_keys=False)


def calibrated_models(cell_file: CellFile, own: Mapping[str, CameraModel]) -> dict[str, CameraModel]:
    """The cell's camera models with the calibrated intrinsics and poses of ``cell_file`` in place of the
    driver's own (``own``: name → model). A camera missing from ``own`` is an error naming the cell's
    cameras; a camera the file does not calibrate keeps its own model."""
    out = dict(own)
    for entry in cell_file.cameras:
        if entry.name not in own:
            raise UnknownNameError(f"camera of {cell_file.path}", entry.name, list(own))
        base = own[entry.name]
        intr = read_intrinsics(entry.intrinsics) if entry.intrinsics else base.intrinsics
        mount = entry.mount or base.mount
        T = read_pose(entry.pose) if entry.pose else base.T_mount_camera
        if (intr.width, intr.height) != (base.intrinsics.width, base.intrinsics.height):
            raise ConfigError(f"camera {entry.name}: {entry.intrinsics} is for {intr.width}x{intr.height} images but "
                              f"the camera delivers {base.intrinsics.width}x{base.intrinsics.height}; calibrate it at "
                              "the resolution it runs at")
        out[entry.name] = CameraModel(entry.name, intr, mount, T, base.has_depth, base.depth_intrinsics)
    return out
