"""Staging the simulated cell for data gathering: pose the arm and the parts without simulating motion.

Seed 001 §6.1 logs, for every training image, where the camera and the part
were. In the cell nothing needs to *move* there: a data-gathering shot only
needs the arm at a joint configuration that puts the camera at a chosen pose
and a part at a chosen pose. :meth:`SimCell.move_tool` plans and streams a
whole Cartesian move through the servos (seconds of simulated time per shot);
:func:`teleport_tool` solves the inverse kinematics once and sets the joints
directly, then recomputes the kinematics (``mj_forward``), so a shot costs one
IK solve and the renders. :func:`pose_part` does the same for a part: the pose
is kept exactly, because no physics step runs (a part inclined on the floor
stays inclined, as if propped by something under it).

These functions take the cell rather than being methods of
:class:`binpick.cell.sim.cell.SimCell`; they use its model, data and index as
its own internals do. Physics resumes from the staged state at the next
motion call (``move_tool``, ``wait``…), with the servo targets at the
teleported joints.

Frames: the cell's base frame is MuJoCo's world frame; poses are ``(4, 4)``
homogeneous transforms in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.sim.cell import SimCell
from binpick.errors import ConfigError
from binpick.geometry.transforms import _check_T, quat_wxyz_from_R

__all__ = ["CellState", "park_part", "pose_part", "reseed_sensor_noise", "restore_state", "save_state",
           "teleport_tool"]


def teleport_tool(cell: SimCell, T_base_tool: np.ndarray, q_seed: np.ndarray | None = None,
                  tol_m: float = 1e-3, tol_rad: float = 5e-3, max_solves: int = 5,
                  collision_free: bool = True) -> np.ndarray | None:
    """Set the arm's joints so that the tool frame is at ``T_base_tool``, without simulating a move.

    Args:
        cell: the simulated cell (changed in place: arm joints, servo targets, commanded pose).
        T_base_tool: ``(4, 4)`` tool (TCP) pose in the base frame.
        q_seed: ``(6,)`` IK start; None = the arm's configuration over the bin (deterministic:
            the result does not depend on where the arm was before).
        tol_m, tol_rad: IK tolerance. The reached pose, not the requested one, is what the
            cameras see (log ``cell.capture(...).T_base_camera``), so a loose tolerance is fine.
        max_solves: IK restarts from the previous solution (a far target takes a few).
        collision_free: refuse configurations where the arm (but its cup) touches the bin,
            the table or a part.

    Returns:
        ``(6,)`` joint angles (rad) set, or None (nothing changed) when IK did not converge
        or the configuration collides.
    """
    T = _check_T(T_base_tool, "T_base_tool")
    if max_solves < 1:
        raise ConfigError(f"max_solves must be >= 1, got {max_solves}")
    q = np.asarray(cell.motion.q_bin if q_seed is None else q_seed, dtype=np.float64)
    for _ in range(max_solves):
        r = cell.ik.solve(T, q, tol_m, tol_rad)
        q = r.q
        if r.converged(tol_m, tol_rad):
            break
    else:
        return None
    if collision_free and not cell.motion.collision_free(q):
        return None
    idx = cell.index
    cell.data.qpos[idx.arm_qpos] = q
    cell.data.qvel[idx.arm_dof] = 0.0
    cell.data.ctrl[idx.arm_actuators] = q
    cell.motion.q_cmd = q.copy()
    cell.motion.T_cmd = cell.ik.forward(q)
    mujoco.mj_forward(cell.model, cell.data)
    return q


def pose_part(cell: SimCell, part_id: int, T_world_part: np.ndarray) -> None:
    """Put part ``part_id`` at ``T_world_part`` exactly (and in the bin), without a physics step.

    The caller chooses a physically sensible pose (e.g. resting on the floor); the cell
    keeps it until the next motion call lets physics act on it.

    Raises:
        ConfigError: ``part_id`` is not one of the cell's parts.
    """
    if part_id not in cell.index.part_ids:
        raise ConfigError(f"part id {part_id} is not in the cell; valid ids: {list(cell.index.part_ids)}")
    T = _check_T(T_world_part, "T_world_part")
    cell._unpark(part_id, T[:3, 3].copy(), quat_wxyz_from_R(T[:3, :3]))
    v = cell.index.part_dof[part_id]
    cell.data.qvel[v: v + 6] = 0.0
    mujoco.mj_forward(cell.model, cell.data)


@dataclass(frozen=True, eq=False)
class CellState:
    """A snapshot of the simulated world (:func:`save_state`): physics state and part statuses."""

    physics: np.ndarray
    status: dict[int, str]
    q_cmd: np.ndarray
    T_cmd: np.ndarray


_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def save_state(cell: SimCell) -> CellState:
    """The whole simulated state (time, joints, velocities, actuators, controls, welds), to try several
    things from the same scene (:func:`restore_state`): a simulator can put the world back, a robot
    cannot, so data gathering may, a controller must not."""
    buf = np.empty(mujoco.mj_stateSize(cell.model, _STATE))
    mujoco.mj_getState(cell.model, cell.data, buf, _STATE)
    return CellState(buf, dict(cell.status), cell.motion.q_cmd.copy(), cell.motion.T_cmd.copy())


def restore_state(cell: SimCell, state: CellState) -> None:
    """Put the cell back to ``state`` exactly (parts parked since are unparked where they were; the
    jaws, if any, open at rest as in a fresh episode). A suction cup's pump and hold are not part of
    the snapshot: restore with the pump off."""
    mujoco.mj_setState(cell.model, cell.data, state.physics, _STATE)
    for pid, status in state.status.items():
        cell.status[pid] = status
        cell._set_part_active(pid, status == "in_bin")
    cell.motion.q_cmd, cell.motion.T_cmd = state.q_cmd.copy(), state.T_cmd.copy()
    if cell.jaw is not None:
        cell.jaw.set_open_instantly()
    mujoco.mj_forward(cell.model, cell.data)


def park_part(cell: SimCell, part_id: int) -> None:
    """Take part ``part_id`` out of the scene (out of sight, no collisions; status ``pending``)."""
    if part_id not in cell.index.part_ids:
        raise ConfigError(f"part id {part_id} is not in the cell; valid ids: {list(cell.index.part_ids)}")
    cell._park(part_id, "pending")
    mujoco.mj_forward(cell.model, cell.data)


def reseed_sensor_noise(cell: SimCell, seed: int) -> None:
    """Restart the cell's sensor-noise stream at ``seed``, so a shot's noise depends only on its own seed
    (a resumed capture run then gives the same bytes as an uninterrupted one)."""
    cell._rng_noise = np.random.default_rng(np.random.SeedSequence([int(seed), 0x6E6F6973]))  # "nois"
