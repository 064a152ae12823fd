"""The one interface every cell implements: the MuJoCo cell now, hardware later.

Everything above ``binpick.cell`` talks to a robot and its cameras only through
:class:`Cell`; nothing above it imports MuJoCo. Poses are 4×4 homogeneous
transforms in metres, ``T_base_x`` mapping frame-x coordinates to the robot
base frame (in the simulated cell the base frame is the world frame). Camera
frames follow OpenCV: x right, y down, z along the optical axis.

The tool is a suction cup or a parallel-jaw gripper (``tool_kind``); the tool
frame's +z points out of the tool, and a jaw closes along its x axis. A call
meant for the other tool raises ConfigError naming the fix (the cell setting
``tool.kind=jaw`` / ``tool.kind=suction``, also as the error's ``hint``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from binpick.cell.description import CellDescription
from binpick.cell.workspace import WorkspaceLimits
from binpick.geometry.camera import CameraIntrinsics


@dataclass(frozen=True)
class Frame:
    """One capture of one camera.

    Attributes:
        camera: the camera's name, e.g. ``overhead``.
        rgb: (H, W, 3) uint8 image as the (distorted) camera delivers it.
        depth_m: (H, W) float32 planar depth in metres (0 where unknown), or
            None for cameras without depth. Registered to ``rgb`` pixel for pixel,
            unless the camera has a separate depth sensor (a Kinect's lower-
            resolution depth frame): then ``meta["depth_intrinsics"]`` is that
            sensor's :class:`CameraIntrinsics` and ``depth_m`` is its
            ``(height, width)`` image. Consumers must index ``depth_m`` with
            :func:`depth_intrinsics` (colour pixels → depth pixels: seed 003
            eq (1), :mod:`binpick.geometry.color_depth_map`).
        intrinsics: pinhole matrix and distortion of this camera (of ``rgb``).
        T_base_camera: camera pose at capture time (OpenCV camera frame); a
            separate depth sensor shares it.
        stamp_s: cell time of the capture, seconds.
        meta: extras, e.g. ``corrupted``, ``depth_intrinsics``.
    """

    camera: str
    rgb: np.ndarray
    depth_m: np.ndarray | None
    intrinsics: CameraIntrinsics
    T_base_camera: np.ndarray
    stamp_s: float
    meta: dict[str, object] = field(default_factory=dict)


def depth_intrinsics(frame: Frame) -> CameraIntrinsics:
    """The intrinsics of ``frame.depth_m``'s pixels: ``frame.meta["depth_intrinsics"]`` when the camera
    has a separate depth sensor, else ``frame.intrinsics`` (depth registered to the colour pixels)."""
    intr = frame.meta.get("depth_intrinsics")
    return intr if isinstance(intr, CameraIntrinsics) else frame.intrinsics


@runtime_checkable
class Cell(Protocol):
    """A robot with a suction cup or a parallel-jaw gripper, and named cameras."""

    @property
    def camera_names(self) -> tuple[str, ...]: ...

    @property
    def workspace(self) -> WorkspaceLimits: ...

    def describe(self) -> CellDescription:
        """The cell's camera models, tool, bin and tray (constant over the cell's life)."""
        ...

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

    @property
    def tool_kind(self) -> str:
        """``"suction"`` or ``"jaw"``."""
        ...

    def reachable_tool_pose(
        self, T_base_tool: np.ndarray, yaw_search: bool = True
    ) -> np.ndarray | None:
        """A collision-free, reachable variant of the pose (rotated about the
        tool axis when ``yaw_search``; a jaw only by a half turn, which grasps
        the same way), or None when there is none."""
        ...

    def tool_pose(self) -> np.ndarray:
        """Current ``T_base_tool`` (measured)."""
        ...

    def set_suction(self, on: bool) -> None: ...

    def vacuum_sealed(self) -> bool:
        """True when the cup holds a vacuum on a part: it sits flat and sealed on it (the simulated cell's
        switch reads the bare bin floor as unsealed; a real switch may not)."""
        ...

    def set_jaw_opening(self, width_m: float) -> None:
        """Jaw tool: move the fingers to a pad-to-pad opening (metres) and wait until they stop,
        at that opening or on an object between them (squeezing with a bounded force).
        Raises ConfigError for a width outside the stroke."""
        ...

    def open_jaws(self) -> None:
        """Jaw tool: open fully."""
        ...

    def close_jaws(self) -> None:
        """Jaw tool: close until the pads stop on an object or the jaws are shut (bounded force)."""
        ...

    def jaw_opening_m(self) -> float:
        """Jaw tool: measured pad-to-pad opening, metres."""
        ...

    def grip_held(self) -> bool:
        """Jaw tool: the grip sensor (a pressure switch on the pads): both pads press on the same
        object and the jaws are not shut on nothing."""
        ...

    def move_tool_until_contact(self, T_base_tool: np.ndarray, speed_m_s: float | None = None,
                                force_n: float = 2.0) -> bool:
        """Jaw tool: a guarded move like ``move_tool`` that stops as soon as the fingers push on
        something with more than ``force_n`` newtons (a wrist force sensor); returns whether it stopped
        on contact."""
        ...

    def wait(self, seconds: float) -> None:
        """Let time pass (the robot holds its pose)."""
        ...

    def home(self) -> None:
        """Move to the home pose, clear of the overhead camera's view."""
        ...

    def recover(self) -> None:
        """After a protective stop (a move raised ProtectiveStopError, and every move raises it until this):
        clear the stop, switch suction off (or open the jaws) and home. Without a stop: the same, minus
        the clearing."""
        ...

    def time_s(self) -> float:
        """Cell clock, seconds."""
        ...
