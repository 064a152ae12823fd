"""A folder of recorded frames replayed as a camera: a :class:`~binpick.cell.interface.Cell` with cameras
and no robot.

Each capture of a camera returns the next of its frames (:mod:`binpick.cell.frame_folder` folders, oldest
first), cycling at the end. The robot side stands still at ``T_base_tool``: motion and tool calls raise
CellError (``set_suction(False)``, the safe state, is accepted), ``wait`` advances the cell clock. Perception
and ``binpick replay`` run on it exactly as on a live cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from binpick.cell.description import CellDescription
from binpick.cell.frame_folder import read_frame_folder
from binpick.cell.hardware.folder_camera import FolderCamera, frame_folders
from binpick.cell.interface import Frame
from binpick.cell.workspace import Box, WorkspaceLimits
from binpick.errors import CellError, ConfigError, UnknownNameError

__all__ = ["FolderCell", "frame_folders"]

_NO_ROBOT = "a folder of recorded frames has no robot to move"


class FolderCell:
    """Recorded frames as a cell (see the module docstring).

    Args:
        folders: frame folders, replayed in this order per camera (a frame's ``frame.json`` names its camera).
        description: the cell's description (e.g. a snapshot's ``cell.json``).
        workspace: the robot's limits (a box around the bin when None).
        T_base_tool: where the standing robot's tool is.
    """

    def __init__(self, folders: Sequence[Path], description: CellDescription,
                 workspace: WorkspaceLimits | None = None, T_base_tool: np.ndarray | None = None) -> None:
        self._desc = description
        by_camera: dict[str, list[Path]] = {}
        for f in folders:
            by_camera.setdefault(read_frame_folder(f).camera, []).append(Path(f))
        self._cameras = {cam: FolderCamera(fs) for cam, fs in by_camera.items()}
        self._T = np.eye(4) if T_base_tool is None else np.asarray(T_base_tool, float)
        b = description.bin
        self._ws = workspace or WorkspaceLimits(
            Box((float(b.lo_xy_m[0]) - 0.3, float(b.lo_xy_m[1]) - 0.3, b.floor_z_m),
                (float(b.hi_xy_m[0]) + 0.3, float(b.hi_xy_m[1]) + 0.3, b.rim_z_m + 0.6)), b.floor_z_m)
        self._t = 0.0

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
        if camera not in self.camera_names:
            raise UnknownNameError("camera", camera, self.camera_names)
        source = self._cameras.get(camera)
        if source is None:
            raise CellError(f"no recorded frames of camera {camera!r}")
        frame = source.next_frame()
        self._t += 1e-3
        return Frame(frame.camera, frame.rgb, frame.depth_m, frame.intrinsics, frame.T_base_camera, self._t,
                     frame.meta)

    # the robot that is not there
    @property
    def tool_kind(self) -> str:
        return self._desc.tool.kind

    def tool_pose(self) -> np.ndarray:
        return self._T.copy()

    def reachable_tool_pose(self, T_base_tool: np.ndarray, yaw_search: bool = True) -> np.ndarray | None:
        return None

    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        raise CellError(_NO_ROBOT)

    def move_tool_until_sealed(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> bool:
        self.vacuum_sealed()  # the tool-kind check
        raise CellError(_NO_ROBOT)

    def move_tool_until_contact(self, T_base_tool: np.ndarray, speed_m_s: float | None = None,
                                force_n: float = 2.0) -> bool:
        self._jaw()
        return False

    def set_suction(self, on: bool) -> None:
        if self.tool_kind != "suction":
            raise ConfigError("the cell's tool is a jaw gripper: suction calls need tool.kind=suction",
                              setting=("tool.kind", "suction"))
        if on:
            raise CellError("a folder of recorded frames has no suction to switch on")

    def vacuum_sealed(self) -> bool:
        if self.tool_kind != "suction":
            raise ConfigError("the cell's tool is a jaw gripper: suction calls need tool.kind=suction",
                              setting=("tool.kind", "suction"))
        return False

    def _jaw(self) -> None:
        if self.tool_kind != "jaw":
            raise ConfigError("the cell's tool is a suction cup: jaw calls need tool.kind=jaw",
                              setting=("tool.kind", "jaw"))
        raise CellError(_NO_ROBOT)

    def set_jaw_opening(self, width_m: float) -> None:
        self._jaw()

    def open_jaws(self) -> None:
        self._jaw()

    def close_jaws(self) -> None:
        self._jaw()

    def jaw_opening_m(self) -> float:
        self._jaw()
        return 0.0

    def grip_held(self) -> bool:
        self._jaw()
        return False

    def wait(self, seconds: float) -> None:
        self._t += max(0.0, float(seconds))

    def home(self) -> None:
        """The standing robot is at home already."""

    def recover(self) -> None:
        """A standing robot has nothing to recover."""

    def time_s(self) -> float:
        return self._t
