"""A calibration checkerboard the cell can place in front of its cameras.

A mocap body (no contacts, no mass) carrying a white backing plate and a
board of ``cols+1`` × ``rows+1`` squares, so that it shows ``cols`` × ``rows``
inner corners. It waits out of sight until a photo session places it. Board
frame: origin at the board's centre on its printed face, z out of the face.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.geometry.transforms import R_from_quat_wxyz, make_T, quat_wxyz_from_R

PARKED_POS = (3.0, -3.0, -2.0)


@dataclass(frozen=True)
class BoardSpec:
    cols: int = 9  # inner corners along the board's x axis (9×6: not symmetric, so its pose is unambiguous)
    rows: int = 6
    square_m: float = 0.025
    margin_m: float = 0.03  # white quiet zone round the squares

    @property
    def size_m(self) -> tuple[float, float]:
        return ((self.cols + 1) * self.square_m, (self.rows + 1) * self.square_m)


def board_xml(spec: BoardSpec) -> tuple[str, str]:
    """(asset XML, worldbody XML) of the board."""
    sx, sy = spec.size_m
    # The builtin checker texture is 2×2 squares; repeat it to get (cols+1)×(rows+1).
    asset = (
        '<texture name="board_tex" type="2d" builtin="checker" rgb1="0.02 0.02 0.02" rgb2="0.96 0.96 0.96" '
        'width="256" height="256"/>'
        f'<material name="board_mat" texture="board_tex" texrepeat="{(spec.cols + 1) / 2} {(spec.rows + 1) / 2}" '
        'specular="0" shininess="0" reflectance="0"/>'
        '<material name="board_back" rgba="0.96 0.96 0.96 1" specular="0"/>'
    )
    body = f"""
<body name="board" mocap="true" pos="{PARKED_POS[0]} {PARKED_POS[1]} {PARKED_POS[2]}">
  <geom name="board_squares" type="box" size="{sx / 2} {sy / 2} 0.0005" pos="0 0 -0.0005" material="board_mat"
        contype="0" conaffinity="0" group="0"/>
  <geom name="board_backing" type="box" size="{sx / 2 + spec.margin_m} {sy / 2 + spec.margin_m} 0.002"
        pos="0 0 -0.0031" material="board_back" contype="0" conaffinity="0" group="0"/>
</body>"""
    return asset, body


def place_board(model: mujoco.MjModel, data: mujoco.MjData, T_world_board: np.ndarray | None) -> None:
    """Put the board at ``T_world_board`` (4,4), or out of sight with None."""
    mocap = int(model.body_mocapid[model.body("board").id])
    if T_world_board is None:
        data.mocap_pos[mocap] = PARKED_POS
        data.mocap_quat[mocap] = (1.0, 0.0, 0.0, 0.0)
    else:
        data.mocap_pos[mocap] = T_world_board[:3, 3]
        data.mocap_quat[mocap] = quat_wxyz_from_R(T_world_board[:3, :3])
    mujoco.mj_kinematics(model, data)


def board_pose(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    mocap = int(model.body_mocapid[model.body("board").id])
    return make_T(R_from_quat_wxyz(data.mocap_quat[mocap]), data.mocap_pos[mocap])


def board_corners_world(model: mujoco.MjModel, data: mujoco.MjData, spec: BoardSpec) -> np.ndarray:
    """(cols*rows, 3) inner corners of the board in the world, row by row along the board's x."""
    T = board_pose(model, data)
    xs = (np.arange(spec.cols) - (spec.cols - 1) / 2) * spec.square_m
    ys = (np.arange(spec.rows) - (spec.rows - 1) / 2) * spec.square_m
    local = np.array([[x, y, 0.0] for y in ys for x in xs])
    return local @ T[:3, :3].T + T[:3, 3]
