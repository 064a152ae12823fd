"""Staging the simulated cell for photos, mixed into SimCell: the calibration board and single parts.

A user holds a checkerboard in front of a camera, keeps a shot only when the
whole board is in view and unhidden, and lays one part in the empty bin for its
photo. :class:`PhotoStaging` does the same in the cell: :meth:`~PhotoStaging.show_board`
places the board (frame: :mod:`binpick.cell.sim.board`),
:meth:`~PhotoStaging.board_unobstructed` is the user's check by eye, and
:meth:`~PhotoStaging.place_part` lays a part on the bin floor and lets it settle.
(:mod:`binpick.cell.sim.staging` poses the arm and parts without simulating motion.)

Frames and units: world (= base) frame, metres; ``(4, 4)`` homogeneous poses; pixels of the
camera's (distorted) image.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from binpick.cell.sim.board import BoardSpec, board_corners_world, place_board
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import R_from_quat_wxyz, invert_T, transform_points

if TYPE_CHECKING:
    from binpick.cell.sim.config import SimCellConfig
    from binpick.cell.sim.motion import ArmMotion
    from binpick.cell.sim.parts import PartGeometry
    from binpick.cell.sim.render import CameraRig, CameraSetup

__all__ = ["CORNER_CLEARANCE_PX", "PhotoStaging"]

#: Pixels around each inner corner of the board that must show the board: the detector's refinement window.
CORNER_CLEARANCE_PX = 6


class PhotoStaging:
    """Photo staging of :class:`~binpick.cell.sim.cell.SimCell`.

    The host provides the attributes below, ``_unpark(pid, pos, quat)`` (put a part back into the
    simulation at a pose) and ``_settled()`` (whether the parts have come to rest).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    config: SimCellConfig
    rig: CameraRig
    motion: ArmMotion
    setups: dict[str, CameraSetup]
    part_types: dict[str, PartGeometry]
    part_kind: dict[int, str]

    if TYPE_CHECKING:  # the host's
        def _unpark(self, pid: int, pos: np.ndarray, quat: np.ndarray) -> None: ...
        def _settled(self) -> bool: ...

    def show_board(self, T_world_board: np.ndarray | None) -> None:
        """Place the calibration board (None: out of sight). Board frame: see ``board.py``."""
        place_board(self.model, self.data, T_world_board)

    @property
    def board_size_m(self) -> tuple[float, float]:
        """``(x, y)`` outline of the calibration board's white backing plate (its squares and margin), metres."""
        spec = BoardSpec()
        return (spec.size_m[0] + 2 * spec.margin_m, spec.size_m[1] + 2 * spec.margin_m)

    def board_unobstructed(self, camera: str) -> bool:
        """Whether every inner corner of the shown board is in view and not hidden (by the robot,
        a part…): the check a user makes by eye before keeping a calibration shot."""
        mujoco.mj_forward(self.model, self.data)
        frame_T = self.rig.T_world_camera(self.data, camera)
        corners = board_corners_world(self.model, self.data, BoardSpec())
        uv = project_points(transform_points(invert_T(frame_T), corners), self.setups[camera].intrinsics)
        ids = self.rig.geom_ids(self.data, camera)
        h, w = ids.shape
        if not np.all(np.isfinite(uv)) or uv.min() < 3 or uv[:, 0].max() > w - 4 or uv[:, 1].max() > h - 4:
            return False
        board_geom = self.model.geom("board_squares").id
        px = np.round(uv).astype(int)
        r = CORNER_CLEARANCE_PX  # the detector's refinement window must see nothing but the board
        if px.min() < r or px[:, 0].max() >= w - r or px[:, 1].max() >= h - r:
            return False
        offsets = np.arange(-r, r + 1)
        rows = px[:, 1, None, None] + offsets[None, :, None]
        cols = px[:, 0, None, None] + offsets[None, None, :]
        return bool(np.all(ids[rows, cols] == board_geom))

    def place_part(self, pid: int, xy_m: tuple[float, float], yaw_rad: float = 0.0,
                   quat_wxyz: np.ndarray | None = None) -> None:
        """Lay a part at ``xy_m`` just above the bin floor and let it settle (photo staging).

        Its z axis points up, turned by ``yaw_rad``; or it has the orientation ``quat_wxyz``
        and falls onto whichever face that leads to.
        """
        geo = self.part_types[self.part_kind[pid]]
        settle_s = 1.5 if quat_wxyz is None else 3.0  # a tipped part rolls onto a face first
        if quat_wxyz is None:
            quat_wxyz = np.array([np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)])
        q = np.asarray(quat_wxyz, float) / np.linalg.norm(quat_wxyz)
        lowest = float((geo.visual_vertices @ R_from_quat_wxyz(q).T)[:, 2].min())
        z = self.config.bin.floor_thickness_m - lowest + 0.002
        self._unpark(pid, np.array([xy_m[0], xy_m[1], z]), q)
        self.motion.hold(self._settled, settle_s)
