"""Indices into a compiled cell model: which qpos, dofs, actuators and geoms are what."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.sim.robot_xml import ARM_JOINTS, JAW_JOINTS, JAW_PADS


@dataclass(frozen=True)
class ModelIndex:
    arm_qpos: np.ndarray  # (6,) qpos addresses of the arm joints
    arm_dof: np.ndarray  # (6,) dof addresses
    arm_actuators: np.ndarray  # (6,) actuator ids of the position servos
    suction_actuator: int  # -1 with the jaw tool
    tcp_site: int
    cup_body: int  # -1 with the jaw tool
    robot_bodies: frozenset[int]
    part_ids: tuple[int, ...]  # 1..n
    part_body: dict[int, int]
    part_qpos: dict[int, int]  # first qpos address of the part's free joint
    part_dof: dict[int, int]
    part_visual_geom: dict[int, int]
    part_collision_geoms: dict[int, tuple[int, ...]]
    part_grip_weld: dict[int, int]  # equality id of the cup-part weld (empty with the jaw tool)
    geom_part_id: np.ndarray  # (ngeom,) uint16, 0 for non-part geoms
    body_part_id: np.ndarray  # (nbody,) int, 0 for non-part bodies
    # The robot bodies meant to touch parts (the cup, or the fingers): a collision check ignores them.
    tool_contact_bodies: frozenset[int] = frozenset()
    jaw_actuators: tuple[int, ...] = ()  # (left, right) finger servos; empty with the suction tool
    jaw_qpos: tuple[int, ...] = ()  # (left, right) qpos addresses of the finger slides
    jaw_dof: tuple[int, ...] = ()
    jaw_pad_geoms: tuple[int, ...] = ()  # (left, right)


def index_model(model: mujoco.MjModel, n_parts: int, tool_kind: str = "suction") -> ModelIndex:
    arm_qpos = np.array([model.jnt_qposadr[model.joint(j).id] for j in ARM_JOINTS])
    arm_dof = np.array([model.jnt_dofadr[model.joint(j).id] for j in ARM_JOINTS])
    arm_act = np.array([model.actuator(j).id for j in ARM_JOINTS])
    base = model.body("base").id
    robot = frozenset(b for b in range(model.nbody) if _is_descendant(model, b, base))
    geom_part = np.zeros(model.ngeom, dtype=np.uint16)
    body_part = np.zeros(model.nbody, dtype=int)
    part_body, part_qpos, part_dof, vis, col = {}, {}, {}, {}, {}
    for pid in range(1, n_parts + 1):
        b = model.body(f"part_{pid}").id
        j = model.joint(f"part_{pid}").id
        part_body[pid], part_qpos[pid], part_dof[pid] = b, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
        body_part[b] = pid
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
        geom_part[geoms] = pid
        vis[pid] = model.geom(f"part_{pid}_vis").id
        col[pid] = tuple(g for g in geoms if g != vis[pid])
    jaw = tool_kind == "jaw"
    cup = -1 if jaw else model.body("cup").id
    jaw_joints = [model.joint(j).id for j in JAW_JOINTS] if jaw else []
    pads = tuple(model.geom(g).id for g in JAW_PADS) if jaw else ()
    return ModelIndex(
        arm_qpos=arm_qpos,
        arm_dof=arm_dof,
        arm_actuators=arm_act,
        suction_actuator=-1 if jaw else model.actuator("suction").id,
        tcp_site=model.site("tcp").id,
        cup_body=cup,
        robot_bodies=robot,
        part_ids=tuple(range(1, n_parts + 1)),
        part_body=part_body,
        part_qpos=part_qpos,
        part_dof=part_dof,
        part_visual_geom=vis,
        part_collision_geoms=col,
        part_grip_weld={} if jaw else {pid: model.equality(f"grip_{pid}").id for pid in range(1, n_parts + 1)},
        geom_part_id=geom_part,
        body_part_id=body_part,
        tool_contact_bodies=frozenset(int(model.geom_bodyid[g]) for g in pads) if jaw else frozenset({cup}),
        jaw_actuators=tuple(model.actuator(j).id for j in JAW_JOINTS) if jaw else (),
        jaw_qpos=tuple(int(model.jnt_qposadr[j]) for j in jaw_joints),
        jaw_dof=tuple(int(model.jnt_dofadr[j]) for j in jaw_joints),
        jaw_pad_geoms=pads,
    )


def _is_descendant(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False
