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
from binpick.cell.description import CameraModel
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["CameraEntry", "RobotEntry", "CellFile", "load_cell_file", "cell_file_text", "calibrated_models"]

MOUNTS = ("fixed", "tool")
SECTIONS = ("cameras", "robot", "tool", "parts")


@dataclass(frozen=True)
class CameraEntry:
    """One camera of ``cell.yaml``: its driver and calibration files (absolute paths, or None)."""

    name: str
    driver: str = "sim"
    intrinsics: Path | None = None
    pose: Path | None = None
    mount: str | None = None  # "fixed" or "tool"; None: the driver's


@dataclass(frozen=True)
class RobotEntry:
    """The robot of ``cell.yaml``: driver, optional home joints (radians) and workspace box (metres)."""

    driver: str = "sim"
    home_joints_rad: tuple[float, ...] | None = None
    workspace_lo_m: tuple[float, float, float] | None = None
    workspace_hi_m: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class CellFile:
    """A parsed ``cell.yaml``."""

    path: Path
    cameras: tuple[CameraEntry, ...] = ()
    robot: RobotEntry = field(default_factory=RobotEntry)
    tool: Mapping[str, object] = field(default_factory=dict)
    parts: tuple[str, ...] = ()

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
    unknown = sorted(set(spec) - {"driver", "intrinsics", "pose", "mount"})
    if unknown:
        raise UnknownNameError(f"key of cameras.{name} in {path}", unknown[0], ["driver", "intrinsics", "pose", "mount"])
    mount = spec.get("mount")
    if mount is not None and mount not in MOUNTS:
        raise UnknownNameError(f"mount of camera {name} in {path}", str(mount), MOUNTS)

    def rel(key: str) -> Path | None:
        v = spec.get(key)
        return None if v is None else (path.parent / str(v)).resolve()

    return CameraEntry(str(name), str(spec.get("driver", "sim")), rel("intrinsics"), rel("pose"), mount)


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
    home = robot.get("home_joints_rad")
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
                   _vec3(path, ws["hi_m"], "hi_m") if "hi_m" in ws else None),
        dict(tool),
        tuple(str((path.parent / p).resolve()) if ("/" in str(p) or str(p).endswith((".stl", ".obj", ".ply")))
              else str(p) for p in parts),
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
