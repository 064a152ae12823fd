"""A cell made of hardware adapters: named camera sources and, optionally, a UR arm with a suction cup.

The camera models come from the cell's description (calibration files), never from the sources: a capture
pairs the source's images with the calibrated intrinsics and, for a camera on the tool, the robot's measured
flange pose times the hand-eye transform. A cell without a robot (cameras only) refuses motion with
CellError, accepts ``set_suction(False)``, the safe state, and reports a standing tool pose.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from binpick.cell.description import CellDescription
from binpick.cell.hardware.camera_source import CameraSource
from binpick.cell.hardware.ur_robot import URRobot
from binpick.cell.interface import Frame
from binpick.cell.workspace import WorkspaceLimits
from binpick.errors import CellError, ConfigError, UnknownNameError

__all__ = ["HardwareCell"]

_NO_ROBOT = "this cell has no robot (cameras only); give it one in cell.yaml's robot section"


def _jaw_refused() -> ConfigError:
    return ConfigError("the cell's tool is a suction cup: jaw calls need tool.kind=jaw", setting=("tool.kind", "jaw"))


class HardwareCell:
    """Cameras and a robot behind the :class:`~binpick.cell.interface.Cell` protocol (see the module docstring).

    Args:
        description: the calibrated camera models, the tool, the bin and the tray.
        cameras: one source per camera of ``description``, by name.
        robot: the arm (None: cameras only).
        workspace: the tool's limits (the robot's, when there is one).
        T_base_tool: where ``tool_pose()`` says the tool is when there is no robot (identity when None).
    """

    def __init__(self, description: CellDescription, cameras: Mapping[str, CameraSource], robot: URRobot | None,
                 workspace: WorkspaceLimits, T_base_tool: np.ndarray | None = None) -> None:
        names = [c.name for c in description.cameras]
        for name in cameras:
            if name not in names:
                raise UnknownNameError("camera of the cell description", name, names)
        missing = [n for n in names if n not in cameras]
        if missing:
            raise ConfigError(f"camera {missing[0]} is described but has no source")
        if description.tool.kind != "suction":
            raise ConfigError("the hardware cell drives a suction cup; a jaw gripper needs its own driver, so set "
                              "tool.kind=suction", setting=("tool.kind", "suction"))
        self._desc = description
        self._cameras = dict(cameras)
        self._robot = robot
        self._ws = workspace
        self._t0 = time.monotonic()
        self._T_standing = np.eye(4) if T_base_tool is None else np.asarray(T_base_tool, float)

    # cameras
    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self._desc.cameras)

    @property
    def workspace(self) -> WorkspaceLimits:
        return self._ws

    def describe(self) -> CellDescription:
        return self._desc

    def capture(self, camera: str) -> Frame:
        if camera not in self._cameras:
            raise UnknownNameError("camera", camera, self.camera_names)
        model = self._desc.camera(camera)
        if model.mount == "tool" and self._robot is None:
            raise CellError(f"camera {camera} is on the tool, and {_NO_ROBOT}")
        T_base_camera = (np.asarray(model.T_mount_camera, float) if model.mount == "fixed"
                         else self._robot.tool_pose() @ np.asarray(model.T_mount_camera, float))  # type: ignore[union-attr]
        stamp = self.time_s()
        grab = self._cameras[camera].grab()
        intr = model.intrinsics
        if grab.rgb.shape[:2] != (intr.height, intr.width):
            raise CellError(f"camera {camera} delivered a {grab.rgb.shape[1]}x{grab.rgb.shape[0]} image but is "
                            f"calibrated for {intr.width}x{intr.height}; calibrate it at the resolution it runs at")
        depth = grab.depth_m if model.has_depth else None
        return Frame(camera, grab.rgb, depth, intr, T_base_camera, stamp, {})

    # the robot
    def _arm(self) -> URRobot:
        if self._robot is None:
            raise CellError(_NO_ROBOT)
        return self._robot

    @property
    def tool_kind(self) -> str:
        return self._desc.tool.kind

    def tool_pose(self) -> np.ndarray:
        return self._T_standing.copy() if self._robot is None else self._robot.tool_pose()

    def reachable_tool_pose(self, T_base_tool: np.ndarray, yaw_search: bool = True) -> np.ndarray | None:
        return None if self._robot is None else self._robot.reachable_tool_pose(T_base_tool, yaw_search)

    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        self._arm().move_tool(T_base_tool, speed_m_s)

    def move_tool_until_sealed(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> bool:
        return self._arm().move_tool_until_sealed(T_base_tool, speed_m_s)

    def set_suction(self, on: bool) -> None:
        if self._robot is None:
            if on:
                raise CellError(_NO_ROBOT)
            return
        self._robot.set_suction(on)

    def vacuum_sealed(self) -> bool:
        return False if self._robot is None else self._robot.vacuum_sealed()

    def set_jaw_opening(self, width_m: float) -> None:
        raise _jaw_refused()

    def open_jaws(self) -> None:
        raise _jaw_refused()

    def close_jaws(self) -> None:
        raise _jaw_refused()

    def jaw_opening_m(self) -> float:
        raise _jaw_refused()

    def grip_held(self) -> bool:
        raise _jaw_refused()

    def move_tool_until_contact(self, T_base_tool: np.ndarray, speed_m_s: float | None = None,
                                force_n: float = 2.0) -> bool:
        raise _jaw_refused()

    def wait(self, seconds: float) -> None:
        if self._robot is None:
            time.sleep(max(0.0, float(seconds)))
        else:
            self._robot.wait(seconds)

    def home(self) -> None:
        self._arm().home()

    def recover(self) -> None:
        """After a protective stop: unlock it, suction off, home."""
        self._arm().recover()

    def time_s(self) -> float:
        return time.monotonic() - self._t0 if self._robot is None else self._robot.time_s()

    def close(self) -> None:
        for source in self._cameras.values():
            source.close()
        if self._robot is not None:
            self._robot.close()
