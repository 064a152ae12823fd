"""Ground truth from the simulator: part states, suction candidates, visibility.

Functions here read a model/data pair and return the simulator-free value
types of ``binpick.cell.truth``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from binpick.cell.sim.scene_xml import RAY_GROUPS_WORLD_AND_PARTS

from binpick.cell.sim.model_index import ModelIndex
from binpick.cell.sim.parts import PartGeometry
from binpick.cell.sim.render import CameraRig
from binpick.cell.truth import GraspCandidate, Visibility
from binpick.geometry.transforms import make_T, R_from_quat_wxyz

CLEARANCE_RAY_M = 0.4
FLAT_TOLERANCE_M = 0.002


def part_pose(data: mujoco.MjData, index: ModelIndex, pid: int) -> np.ndarray:
    """``T_world_part`` (4,4) from the part's free joint."""
    a = index.part_qpos[pid]
    return make_T(R_from_quat_wxyz(data.qpos[a + 3 : a + 7]), data.qpos[a : a + 3])


def grasp_candidates(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: ModelIndex,
    part_geometry: dict[int, PartGeometry],
    part_ids: list[int],
    footprint_radius_m: float,
) -> tuple[GraspCandidate, ...]:
    """Every suction site of the given parts in the world, with a clearance verdict.

    A site is ``clear`` when rays cast back along its normal from the site and
    from a ring of ``footprint_radius_m`` around it all reach this part first,
    within ``FLAT_TOLERANCE_M`` of the site's plane: nothing lies above it
    and the cup's footprint is flat and entirely on the part.
    """
    out = []
    geom = np.zeros(1, dtype=np.int32)
    for pid in part_ids:
        geo = part_geometry[pid]
        T = part_pose(data, index, pid)
        for p_local, n_local in zip(geo.suction_sites, geo.suction_normals, strict=True):
            p = T[:3, :3] @ p_local + T[:3, 3]
            n = T[:3, :3] @ n_local
            obstruction = _footprint_obstruction(model, data, index, pid, p, n, footprint_radius_m, geom)
            out.append(GraspCandidate(pid, p, n, not obstruction, obstruction))
    return tuple(out)


def _footprint_obstruction(model, data, index, pid, p, n, radius, geom) -> str:
    """'' when the footprint is clear, else 'covered' or 'not_flat'."""
    u = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(u) < 0.1:
        u = np.cross(n, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    offsets = [np.zeros(3)] + [radius * (np.cos(a) * u + np.sin(a) * v) for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    for off in offsets:
        start = p + off + CLEARANCE_RAY_M * n
        d = mujoco.mj_ray(model, data, start, -n, RAY_GROUPS_WORLD_AND_PARTS, 1, -1, geom)
        hit = int(index.geom_part_id[geom[0]]) if d >= 0 and geom[0] >= 0 else 0
        if hit not in (0, pid) and d < CLEARANCE_RAY_M - FLAT_TOLERANCE_M:
            return "covered"
        if hit != pid or abs(d - CLEARANCE_RAY_M) > FLAT_TOLERANCE_M:
            return "not_flat"
    return ""


def visibility(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: ModelIndex,
    rig: CameraRig,
    camera: str,
    part_ids: list[int],
    min_overlap_px: int = 5,
) -> tuple[dict[int, Visibility], np.ndarray]:
    """Visible and unoccluded pixel counts, and occluders, of each part in one camera.

    Each part is rendered alone (the others moved far away in a scratch copy
    of the state, the robot hidden) to get the pixels it would cover; the
    visible pixels are those the full render shows (the robot may hide some);
    a part ``j`` occludes
    ``i`` where the full render shows ``j`` on at least ``min_overlap_px`` of
    those pixels. Returns the per-part values and the full instance image.
    """
    full = rig.instances(data, camera)
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    out: dict[int, Visibility] = {}
    for pid in part_ids:
        for other in part_ids:
            a = index.part_qpos[other]
            scratch.qpos[a : a + 3] = data.qpos[a : a + 3] if other == pid else (0.0, 0.0, -50.0 - other)
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_camlight(model, scratch)
        alone = rig.instances(scratch, camera, hide_robot=True) == pid
        seen_there = full[alone]
        occluders = [int(j) for j in np.unique(seen_there) if j not in (0, pid) and np.sum(seen_there == j) >= min_overlap_px]
        out[pid] = Visibility(pid, int(np.sum(full == pid)), int(alone.sum()), tuple(sorted(occluders)))
    return out, full
