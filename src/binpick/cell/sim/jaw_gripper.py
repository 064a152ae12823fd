"""The parallel-jaw gripper's state: finger set point, measured opening, and the grip check.

The fingers are driven by integrated-velocity servos (``robot_xml``): every
control period :meth:`JawGripper.update` sets the pads' speed so that the
servo set point walks towards the goal opening at the closing speed and lands
on it. Closing on a part, the pads stop at its faces while the set point runs
on to the closed end; the servo then saturates at its force limit, so each pad
squeezes with at most ``tool.jaw_force_n``.

The grip check stands in for seed 003's pressure sensor ("after the gripper is
closed and the manipulator rises, if the pressure sensor … can feel the
constant pressure … the pose is labeled positive"): both pads press on the
same part, each with a good share of the force limit, and the jaws are not
shut on nothing. Like a sensor in the pads' inner faces, it feels only force
along the closing direction: finger tips pressing down on a part's top do not
count as a grip.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.model_index import ModelIndex
from binpick.errors import ConfigError

CONTACT_DIST_M = 0.0005  # a contact this close (or penetrating) counts as touching
GRIP_MIN_GAP_M = 0.002  # an opening within this of the closed end reads as closed on nothing
GRIP_MIN_FORCE_FRACTION = 0.25  # share of the force limit each pad must feel to read as pressure
STOPPED_SPEED_M_S = 0.002


@dataclass(frozen=True)
class GripReading:
    """What the jaw's sensors say at one instant.

    Attributes:
        opening_m: measured pad-to-pad distance, metres.
        part_id: the part both pads press on (0: none, or each on a different part).
        pad_force_n: (left, right) force on the pads from that part along the closing
            direction (the tool's x axis), newtons; from every part when ``part_id`` is 0.
        held: the grip check: both pads press on ``part_id`` and the jaws are not shut.
    """

    opening_m: float
    part_id: int
    pad_force_n: tuple[float, float]
    held: bool


class JawGripper:
    """Stateful: the goal opening; reads pads and contacts from ``data`` on demand."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, index: ModelIndex,
                 config: SimCellConfig) -> None:
        self.model, self.data, self.index, self.tool = model, data, index, config.tool
        self.control_dt_s = config.control_dt_s
        self._act = [int(model.actuator_actadr[a]) for a in index.jaw_actuators]
        self._pad_body = [int(model.geom_bodyid[g]) for g in index.jaw_pad_geoms]
        self._force = np.zeros(6)
        self.goal_m = self.tool.jaw_max_opening_m
        self.set_open_instantly()

    # --------------------------------------------------------------- commands
    def set_goal(self, width_m: float) -> None:
        """Aim the fingers at an opening of ``width_m`` metres (pad to pad); applied by ``update``."""
        lo, hi = self.tool.jaw_min_opening_m, self.tool.jaw_max_opening_m
        if not np.isfinite(width_m) or not lo - 1e-9 <= width_m <= hi + 1e-9:
            raise ConfigError(f"jaw opening {width_m * 1e3:.1f} mm is outside the stroke {lo * 1e3:.1f}.."
                              f"{hi * 1e3:.1f} mm (tool.jaw_min_opening_m, tool.jaw_max_opening_m)")
        self.goal_m = float(np.clip(width_m, lo, hi))
        self.update()

    def set_open_instantly(self) -> None:
        """Fingers and set point at the open end, at rest (a fresh episode)."""
        half = self.tool.jaw_max_opening_m / 2
        self.goal_m = self.tool.jaw_max_opening_m
        for qa, va, aa, u in zip(self.index.jaw_qpos, self.index.jaw_dof, self._act, self.index.jaw_actuators,
                                 strict=True):
            self.data.qpos[qa], self.data.qvel[va], self.data.act[aa], self.data.ctrl[u] = half, 0.0, half, 0.0

    def update(self) -> None:
        """One control period: pad speed that brings the set point onto the goal, at most the closing speed."""
        v_max = self.tool.jaw_closing_speed_m_s / 2  # each pad moves half the opening's rate
        for aa, u in zip(self._act, self.index.jaw_actuators, strict=True):
            v = (self.goal_m / 2 - float(self.data.act[aa])) / self.control_dt_s
            self.data.ctrl[u] = float(np.clip(v, -v_max, v_max))

    # --------------------------------------------------------------- sensing
    def opening_m(self) -> float:
        """Measured pad-to-pad distance, metres."""
        return float(sum(self.data.qpos[a] for a in self.index.jaw_qpos))

    def settled(self) -> bool:
        """The set point has reached the goal and the fingers have stopped (on a part or at the goal)."""
        at_goal = all(abs(float(self.data.act[a]) - self.goal_m / 2) < 1e-6 for a in self._act)
        speed = max(abs(float(self.data.qvel[v])) for v in self.index.jaw_dof)
        return at_goal and speed < STOPPED_SPEED_M_S

    def move_time_s(self) -> float:
        """An upper bound on the time a full stroke takes at the closing speed, seconds."""
        stroke = self.tool.jaw_max_opening_m - self.tool.jaw_min_opening_m
        return stroke / self.tool.jaw_closing_speed_m_s + 0.5

    def read(self) -> GripReading:
        """Pads, contacts and the grip check now."""
        per_pad: list[dict[int, float]] = [{}, {}]
        d, m = self.data, self.model
        closing_axis = d.site_xmat[self.index.tcp_site].reshape(3, 3)[:, 0]
        for k in range(d.ncon):
            c = d.contact[k]
            if c.dist > CONTACT_DIST_M:
                continue
            for side, pad in enumerate(self.index.jaw_pad_geoms):
                other = c.geom2 if c.geom1 == pad else c.geom1 if c.geom2 == pad else -1
                pid = int(self.index.geom_part_id[other]) if other >= 0 else 0
                if pid:
                    mujoco.mj_contactForce(m, d, k, self._force)
                    f_world = c.frame.reshape(3, 3).T @ self._force[:3]  # rows of frame: normal, tangents
                    per_pad[side][pid] = per_pad[side].get(pid, 0.0) + abs(float(f_world @ closing_axis))
        opening = self.opening_m()
        common = set(per_pad[0]) & set(per_pad[1])
        if not common:
            return GripReading(opening, 0, (sum(per_pad[0].values()), sum(per_pad[1].values())), False)
        pid = max(common, key=lambda p: min(per_pad[0][p], per_pad[1][p]))
        forces = (per_pad[0][pid], per_pad[1][pid])
        pressing = min(forces) >= GRIP_MIN_FORCE_FRACTION * self.tool.jaw_force_n
        not_shut = opening > self.tool.jaw_min_opening_m + GRIP_MIN_GAP_M
        return GripReading(opening, pid, forces, bool(pressing and not_shut))

    def push_n(self) -> float:
        """Total contact force on both fingers from anything (parts, the bin), newtons: what a wrist
        force sensor would feel while the fingers press on something."""
        total, pads = 0.0, set(self.index.jaw_pad_geoms)  # each finger is its pad
        for k in range(self.data.ncon):
            c = self.data.contact[k]
            if c.dist <= CONTACT_DIST_M and (c.geom1 in pads or c.geom2 in pads):
                mujoco.mj_contactForce(self.model, self.data, k, self._force)
                total += abs(float(self._force[0]))
        return total

    def held_part(self) -> int | None:
        """Ground truth: the part the grip check says is held, or None."""
        r = self.read()
        return r.part_id if r.held else None
