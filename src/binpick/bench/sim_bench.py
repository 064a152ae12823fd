"""``binpick bench sim``: physics, rendering and IK speed of the simulated cell."""

from __future__ import annotations

import platform
import statistics
import time

import mujoco
import numpy as np

from binpick.bench.timing import median_ms
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.transforms import R_TOOL_DOWN, make_T


def physics_steps_per_s(cell: SimCell, steps: int, sleep: bool) -> float:
    """Steps per second of the settled bin, with part sleeping on or off (everything awake)."""
    m, d = cell.model, cell.data
    flags = m.opt.enableflags
    bit = int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    m.opt.enableflags = (flags | bit) if sleep else (flags & ~bit)
    try:
        if not sleep:  # wake every part: a nudge of velocity makes the next step wake its tree
            for pid in cell.parts_in_bin():
                d.qvel[cell.index.part_dof[pid] + 2] = -1e-4
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return steps / (time.perf_counter() - t0)
    finally:
        m.opt.enableflags = flags


def render_ms(cell: SimCell, repeats: int) -> dict[str, dict[str, float]]:
    mujoco.mj_forward(cell.model, cell.data)
    out = {}
    for cam in cell.camera_names:
        out[cam] = {
            "rgb_ms": median_ms(lambda c=cam: cell.rig.rgb(cell.data, c), repeats),
            "depth_ms": median_ms(lambda c=cam: cell.rig.depth_m(cell.data, c), repeats),
            "segmentation_ms": median_ms(lambda c=cam: cell.rig.instances(cell.data, c), repeats),
        }
    return out


def ik_ms_per_solve(cell: SimCell, n: int, seed: int = 0) -> dict[str, float]:
    """Median time of one IK solve to random down-pointing targets over the bin, and accuracy."""
    rng = np.random.default_rng(seed)
    b = cell.config.bin
    times, pos_err = [], []
    for _ in range(n):
        p = np.array([
            b.center_xy_m[0] + rng.uniform(-0.4, 0.4) * b.inner_size_m[0],
            b.center_xy_m[1] + rng.uniform(-0.4, 0.4) * b.inner_size_m[1],
            rng.uniform(0.05, 0.3),
        ])
        T = make_T(R_TOOL_DOWN, p)
        t0 = time.perf_counter()
        r = cell.ik.solve(T, cell.motion.q_bin, 5e-5, 3e-4)
        times.append(time.perf_counter() - t0)
        pos_err.append(r.position_error_m)
    return {"ms_per_solve": 1e3 * statistics.median(times), "max_position_error_mm": 1e3 * max(pos_err)}


def bench_sim(repeats: int = 20, steps: int = 2000, ik_solves: int = 200, progress=lambda msg: None) -> dict:
    result: dict = {"machine": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                                "processor": platform.processor() or platform.machine()}}
    physics = {}
    for n in (10, 20):
        progress(f"physics with {n} parts")
        cell = SimCell(SimCellConfig(n_parts=n, parts=("bracket", "cuboid", "octagonal_prism")))
        physics[f"{n}_parts"] = {
            "steps_per_s_sleeping_allowed": physics_steps_per_s(cell, steps, sleep=True),
            "steps_per_s_all_awake": physics_steps_per_s(cell, steps, sleep=False),
            "timestep_s": cell.model.opt.timestep,
        }
        if n == 20:
            progress("rendering")
            result["render_ms"] = render_ms(cell, repeats)
            progress("inverse kinematics")
            result["ik"] = ik_ms_per_solve(cell, ik_solves)
        cell.rig.close()
    result["physics"] = physics
    return result
