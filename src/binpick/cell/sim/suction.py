"""The suction cup's pressure switch: sealed only when the whole lip sits flat on one part.

A real vacuum switch trips when the cup's lip closes on a surface all round.
We model it geometrically: rays cast along the tool axis from points on the
lip circle must all hit the same part, within the adhesion gap, and the lip
must sit within ``spread_max_m`` of flat (a 3 mm spread over a 27 mm lip is
about 6°, the ±7° tolerance seed 001 measured for its pads). A tilted or edge
contact, or a lip half over a hole or a neighbour, reads as no seal.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.sim.scene_xml import RAY_GROUPS_WORLD_AND_PARTS

RAY_BACKOFF_M = 0.005  # rays start this far behind the lip, inside the cup


@dataclass(frozen=True)
class SealReading:
    sealed: bool
    body_id: int  # body under the lip (-1 if the rays disagree or hit nothing)
    gap_m: float  # mean lip-to-surface distance, inf when nothing is under the lip
    spread_m: float


def read_seal(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    tcp_site: int,
    lip_radius_m: float,
    gap_max_m: float,
    spread_max_m: float,
    n_rays: int = 8,
) -> SealReading:
    """Cast ``n_rays`` along the tool axis from the lip circle and decide the seal."""
    R = data.site_xmat[tcp_site].reshape(3, 3)
    origin = data.site_xpos[tcp_site]
    axis = R[:, 2]
    angles = np.linspace(0.0, 2 * np.pi, n_rays, endpoint=False)
    geom = np.zeros(1, dtype=np.int32)
    dists, bodies = [], set()
    for a in angles:
        p = origin + lip_radius_m * (np.cos(a) * R[:, 0] + np.sin(a) * R[:, 1]) - RAY_BACKOFF_M * axis
        d = mujoco.mj_ray(model, data, p, axis, RAY_GROUPS_WORLD_AND_PARTS, 1, -1, geom)
        if d < 0 or geom[0] < 0:
            return SealReading(False, -1, float("inf"), float("inf"))
        dists.append(d - RAY_BACKOFF_M)
        bodies.add(int(model.geom_bodyid[geom[0]]))
    d = np.asarray(dists)
    spread = float(d.max() - d.min())
    gap = float(d.mean())
    body = bodies.pop() if len(bodies) == 1 else -1
    sealed = body > 0 and spread <= spread_max_m and -RAY_BACKOFF_M <= d.min() and d.max() <= gap_max_m
    return SealReading(bool(sealed), body, gap, spread)
