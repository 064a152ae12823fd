"""A ``cell.yaml`` (:mod:`binpick.cell.cell_file`) that names hardware drivers, made into a
:class:`~binpick.cell.hardware.hardware_cell.HardwareCell`.

Camera drivers: ``folder`` (``path``: frame folders replayed as a camera), ``opencv`` (``device``: an index,
stream URL or video file; ``width_px``, ``height_px``, ``flush``) and ``realsense`` (``serial``,
``width_px``, ``height_px``, ``fps``). Robot drivers: ``ur`` (``host`` and the other
:class:`~binpick.cell.hardware.ur_robot.URConfig` fields) and ``none`` (cameras only). Hardware needs the
file's ``bin`` and ``tray`` sections and every camera's pose file; a camera without an intrinsics file uses
its source's own (a RealSense's factory calibration, a recorded frame's).

``dry_run`` replaces the UR's ``ur_rtde`` transport with the recording dry run; nothing is sent anywhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from binpick.cell.camera_files import read_intrinsics, read_pose
from binpick.cell.cell_file import CameraEntry, CellFile
from binpick.cell.description import CameraModel, CellDescription, ToolDescription
from binpick.cell.hardware.camera_source import CameraSource
from binpick.cell.hardware.folder_camera import FolderCamera, frame_folders
from binpick.cell.hardware.hardware_cell import HardwareCell
from binpick.cell.hardware.opencv_camera import OpenCVCamera
from binpick.cell.hardware.realsense_camera import RealSenseCamera
from binpick.cell.hardware.ur_dry_run import DigitalIn, DryRunTransport
from binpick.cell.hardware.ur_robot import URConfig, URRobot, ur_pose_from_T
from binpick.cell.hardware.ur_transport import RtdeTransport
from binpick.cell.workspace import Box, WorkspaceLimits, limits_over_regions
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["CAMERA_DRIVERS", "ROBOT_DRIVERS", "is_hardware", "hardware_description", "hardware_workspace",
           "hardware_cell"]

CAMERA_DRIVERS = ("folder", "opencv", "realsense")
ROBOT_DRIVERS = ("ur", "none")
WALL_CLEARANCE_M = 0.03  # the safe height above the highest rim
SIDE_CLEARANCE_M = 0.003  # the gap between the cup's rim and a wall
FLOOR_PRESS_M = 0.005  # how far a cup may be pressed past a floor
DRY_RUN_HOME_ABOVE_M = 0.25  # the dry run's home: this far above the bin's rim, pointing down


def is_hardware(cf: CellFile) -> bool:
    """Whether the file names any driver other than the simulated cell's."""
    return cf.robot.driver != "sim" or any(c.driver != "sim" for c in cf.cameras)


def _source(entry: CameraEntry) -> CameraSource:
    s = dict(entry.settings)

    def opt_int(key: str) -> int | None:
        v = s.get(key)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < 0:
            raise ConfigError(f"camera {entry.name}: {key} must be a whole number, got {v!r}")
        return int(v)

    if entry.driver == "folder":
        if not s.get("path"):
            raise ConfigError(f"camera {entry.name}: the folder driver needs path, a folder of frame folders")
        return FolderCamera(frame_folders(s["path"]))  # type: ignore[arg-type]
    if entry.driver == "opencv":
        device = s.get("device", 0)
        device = int(device) if isinstance(device, int) or str(device).isdigit() else str(device)
        return OpenCVCamera(device, opt_int("width_px"), opt_int("height_px"), opt_int("flush"))
    if entry.driver == "realsense":
        return RealSenseCamera(None if s.get("serial") is None else str(s["serial"]), opt_int("width_px") or 640,
                               opt_int("height_px") or 480, opt_int("fps") or 30)
    raise UnknownNameError(f"driver of camera {entry.name}", entry.driver, CAMERA_DRIVERS)


def hardware_description(cf: CellFile, sources: Mapping[str, CameraSource]) -> CellDescription:
    """The cell's description from the file's calibration files, tool, bin and tray."""
    if cf.bin is None or cf.tray is None:
        raise ConfigError(f"cell file {cf.path}: a hardware cell needs the bin and tray sections (center_xy_m, "
                          "inner_size_m, floor_z_m, rim_z_m in the robot's base frame, metres)")
    models = []
    for entry in cf.cameras:
        src = sources[entry.name]
        intr = read_intrinsics(entry.intrinsics) if entry.intrinsics else src.own_intrinsics()
        if intr is None:
            raise ConfigError(f"camera {entry.name} in {cf.path} has no intrinsics file; calibrate the camera "
                              "and name its YAML as intrinsics")
        if entry.pose is None:
            raise ConfigError(f"camera {entry.name} in {cf.path} has no pose file; calibrate its pose (hand-eye) "
                              "and name the YAML as pose")
        models.append(CameraModel(entry.name, intr, entry.mount or "fixed", read_pose(entry.pose), src.has_depth))  # type: ignore[arg-type]
    kind = str(cf.tool.get("kind", "suction"))
    try:
        params = {k: float(v) for k, v in cf.tool.items() if k != "kind"}  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"cell file {cf.path}: tool sizes are numbers in metres") from None
    params.setdefault("cup_radius_m", 0.015)
    return CellDescription(tuple(models), ToolDescription(kind, params), cf.bin, cf.tray)  # type: ignore[arg-type]


def hardware_workspace(cf: CellFile, desc: CellDescription) -> WorkspaceLimits:
    """The tool's limits: the file's reach box (default: 0.3 m around the bin and the tray, up to 0.6 m above
    the higher rim), low only inside the bin and the tray, clear of their walls by the cup's radius."""
    b, t = desc.bin, desc.tray
    top = max(b.rim_z_m, t.rim_z_m)
    lo = np.minimum(b.lo_xy_m, t.lo_xy_m) - 0.3
    hi = np.maximum(b.hi_xy_m, t.hi_xy_m) + 0.3
    reach = Box(cf.robot.workspace_lo_m or (float(lo[0]), float(lo[1]), min(b.floor_z_m, t.floor_z_m) - 0.01),
                cf.robot.workspace_hi_m or (float(hi[0]), float(hi[1]), top + 0.6))
    shrink = float(desc.tool.params.get("cup_radius_m", 0.015)) + SIDE_CLEARANCE_M
    return limits_over_regions(reach, top + WALL_CLEARANCE_M,
                               (("bin", b.center_xy_m, b.inner_size_m, b.floor_z_m),
                                ("tray", t.center_xy_m, t.inner_size_m, t.floor_z_m)), shrink, FLOOR_PRESS_M)


def _ur_config(cf: CellFile) -> URConfig:
    fields = {f.name: f for f in dataclasses.fields(URConfig)}
    settings = dict(cf.robot.settings)
    unknown = sorted(set(settings) - set(fields))
    if unknown:
        raise UnknownNameError(f"key of robot in {cf.path}", unknown[0], [*fields, "driver", "home_joints_rad",
                                                                         "workspace"])
    if cf.robot.home_joints_rad is not None:
        settings["home_joints_rad"] = tuple(cf.robot.home_joints_rad)
    try:
        typed = {k: (type(fields[k].default)(v) if not isinstance(fields[k].default, tuple) else tuple(v))
                 for k, v in settings.items()}
        return URConfig(**typed)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"cell file {cf.path}: robot {e}") from None


def hardware_cell(cf: CellFile, dry_run: bool = False, digital_in: DigitalIn | None = None) -> HardwareCell:
    """The hardware cell of ``cf`` (see the module docstring).

    Args:
        cf: a parsed cell file naming hardware drivers.
        dry_run: drive the UR through the recording dry run instead of ``ur_rtde``.
        digital_in: the dry run's digital inputs (None: all low; the vacuum never reads sealed).
    """
    if cf.robot.driver not in ROBOT_DRIVERS:
        raise UnknownNameError(f"robot driver of {cf.path}", cf.robot.driver, ROBOT_DRIVERS)
    if not cf.cameras:
        raise ConfigError(f"cell file {cf.path} names no cameras")
    sources: dict[str, CameraSource] = {}
    try:
        for entry in cf.cameras:
            sources[entry.name] = _source(entry)
        desc = hardware_description(cf, sources)
        ws = hardware_workspace(cf, desc)
        robot = None
        T_home = np.eye(4)  # above the bin, pointing down: the dry run's home, a robotless cell's tool pose
        T_home[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T_home[:3, 3] = [*desc.bin.center_xy_m, max(desc.bin.rim_z_m, desc.tray.rim_z_m) + DRY_RUN_HOME_ABOVE_M]
        if cf.robot.driver == "ur":
            ur = _ur_config(cf)
            if dry_run:
                transport = DryRunTransport(ur.home_joints_rad, ur_pose_from_T(T_home), digital_in=digital_in)
            else:
                if not ur.host:
                    raise ConfigError(f"cell file {cf.path}: the ur robot needs host, the controller's address")
                transport = RtdeTransport(ur.host)
            robot = URRobot(transport, ws, ur)  # type: ignore[arg-type]
        return HardwareCell(desc, sources, robot, ws, T_home)
    except BaseException:
        for src in sources.values():
            src.close()
        raise
