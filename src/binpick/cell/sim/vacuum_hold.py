"""The sealed cup's hold: a weld between cup and part while the vacuum is on.

MuJoCo's adhesion actuator pulls the cup onto the surface over the last
millimetres and closes the seal, but adhesion alone lets a part pivot about
its contacts and peel off when a neighbour or a wall drags at it. A sealed vacuum cup instead holds
a part rigidly until the pull-off force is exceeded: the weld does that, and
breaks (the part is torn off) when its constraint force exceeds
``hold_force_n``.
"""

from __future__ import annotations

import mujoco
import numpy as np

LIP_CLEARANCE_M = 0.0002


def engage(
    model: mujoco.MjModel, data: mujoco.MjData, eq_id: int, cup_body: int, part_body: int, lip_gap_m: float
) -> None:
    """Activate the weld, holding the part as it is relative to the cup but with the
    surface exactly on the lip (``lip_gap_m`` closed), so weld and contact do not fight."""
    R_wc = data.xmat[cup_body].reshape(3, 3)
    p_cp = R_wc.T @ (data.xpos[part_body] - data.xpos[cup_body])
    p_cp[2] -= lip_gap_m - LIP_CLEARANCE_M  # the cup's +z is the tool axis, out of the cup
    q_cp = np.zeros(4)
    mujoco.mju_mulQuat(q_cp, _conj(data.xquat[cup_body]), data.xquat[part_body])
    model.eq_data[eq_id, 0:3] = 0.0  # anchor at the part's origin
    model.eq_data[eq_id, 3:6] = p_cp
    model.eq_data[eq_id, 6:10] = q_cp
    model.eq_data[eq_id, 10] = 1.0  # torque scale
    data.eq_active[eq_id] = 1


def release(data: mujoco.MjData, eq_id: int) -> None:
    data.eq_active[eq_id] = 0


def weld_force_n(model: mujoco.MjModel, data: mujoco.MjData, eq_id: int) -> float:
    """Magnitude of the weld's translational constraint force in the last step, newtons."""
    rows = np.flatnonzero(
        (data.efc_type[: data.nefc] == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)) & (data.efc_id[: data.nefc] == eq_id)
    )
    if rows.size < 3:
        return 0.0
    return float(np.linalg.norm(data.efc_force[rows[:3]]))


def _conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])
