"""The one interface every cell implements: the MuJoCo cell now, hardware later.

Everything above ``binpick.cell`` talks to a robot and its cameras only through
:class:`Cell`; nothing above it imports MuJoCo. Poses are 4×4 homogeneous
transforms in metres, ``T_base_x`` mapping frame-x coordinates to the robot
base frame (in the simulated cell the base frame is the world frame). Camera
frames follow OpenCV: x right, y down, z along the optical axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from binpick.cell.workspace import WorkspaceLimits
from binpick.geometry.camera import CameraIntrinsics


@dataclass(frozen=True)
class Frame:
    """One capture of one camera.

    Attributes:
        camera: the camera's name, e.g. ``overhead``.
        rgb: (H, W, 3) uint8 image as the (distorted) camera delivers it.
        depth_m: (H, W) float32 planar depth in metres (0 where unknown), or
            None for cameras without depth.
        intrinsics: pinhole matrix and distortion of this camera.
        T_base_camera: camera pose at capture time (OpenCV camera frame).
        stamp_s: cell time of the capture, seconds.
    """

    camera: str
    rgb: np.ndarray
    depth_m: np.ndarray | None
    intrinsics: CameraIntrinsics
    T_base_camera: np.ndarray
    stamp_s: float
    meta: dict[str, object] = field(default_factory=dict)


@runtime_checkable
class Cell(Protocol):
    """A robot with a suction tool and named cameras."""

    @property
    def camera_names(self) -> tuple[str, ...]: ...

    @property
    def workspace(self) -> WorkspaceLimits: ...

    def capture(self, camera: str) -> Frame:
        """Capture one frame; raises UnknownNameError for an unknown camera."""
        ...

    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        """Move the tool centre point along a straight line to ``T_base_tool``.

        Raises WorkspaceViolationError (and does not move) when any point of
        the path leaves the workspace limits, UnreachableError when no joint
        path reaches it.
        """
        ...

    def move_tool_until_sealed(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> bool:
        """A guarded move: like ``move_tool``, but stop as soon as the vacuum switch reads sealed.

        Returns whether the cup is sealed at the end. Suction must be on.
        """
        ...

    def reachable_tool_pose(
        self, T_base_tool: np.ndarray, yaw_search: bool = True
    ) -> np.ndarray | None:
        """A collision-free, reachable variant of the pose (rotated about the
        tool axis when ``yaw_search``), or None when there is none."""
        ...

    def tool_pose(self) -> np.ndarray:
        """Current ``T_base_tool`` (measured)."""
        ...

    def set_suction(self, on: bool) -> None: ...

    def vacuum_sealed(self) -> bool:
        """True when the cup holds a vacuum: it sits flat and sealed on a surface."""
        ...

    def wait(self, seconds: float) -> None:
        """Let time pass (the robot holds its pose)."""
        ...

    def home(self) -> None:
        """Move to the home pose, clear of the overhead camera's view."""
        ...

    def time_s(self) -> float:
        """Cell clock, seconds."""
        ...
