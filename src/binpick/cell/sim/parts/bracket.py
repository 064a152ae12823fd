"""The built-in ``bracket``: a rotationally symmetric stamped-steel strut bracket.

Shape (a shallow hat, opening downward): a flat circular top plate, a sloped
conical wall and a flat outer rim, all of one sheet thickness; hollow underneath.
Built in a frame with z = 0 on the rim's underside, then recentred on the
centre of mass by :func:`make_part`. Units: metres, radians.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.sim.parts.geometry import Hull, PartGeometry, keep_sites_that_fit, make_part
from binpick.cell.sim.parts.primitives import revolve, revolved_sector_hull

OUTER_RADIUS_M = 0.0805  # 161 mm diameter
HEIGHT_M = 0.025  # rim underside to top plate surface
THICKNESS_M = 0.003  # sheet thickness
TOP_RADIUS_M = 0.045  # flat top plate (upper surface) radius
RIM_INNER_RADIUS_M = 0.065  # where the wall meets the rim's upper surface
VISUAL_SEGMENTS = 64
COLLISION_SECTORS = 12
RGBA = (0.62, 0.64, 0.67, 1.0)  # galvanised steel grey


def _line_intersection(p: np.ndarray, d: np.ndarray, z: float) -> np.ndarray:
    """Point of the (r, z) line ``p + s d`` at height ``z``."""
    s = (z - p[1]) / d[1]
    return p + s * d


def bracket_profile() -> dict[str, np.ndarray]:
    """Key (r, z) points of the sheet cross-section, metres.

    Upper surface: ``p0`` (axis) -> ``p1`` (top plate edge) -> ``p2`` (wall foot)
    -> ``p3`` (outer edge); lower surface: the same offset by the sheet
    thickness, with corners ``q1`` (under the top plate edge) and ``q2`` (under
    the wall foot) and ``q3`` = (outer radius, 0).
    """
    h, t = HEIGHT_M, THICKNESS_M
    p1 = np.array([TOP_RADIUS_M, h])
    p2 = np.array([RIM_INNER_RADIUS_M, t])
    d = (p2 - p1) / np.linalg.norm(p2 - p1)
    n_in = np.array([d[1], -d[0]])  # points down and towards the axis
    if n_in[1] > 0:
        n_in = -n_in
    off = p1 + t * n_in
    return {
        "p0": np.array([0.0, h]),
        "p1": p1,
        "p2": p2,
        "p3": np.array([OUTER_RADIUS_M, t]),
        "q0": np.array([0.0, h - t]),
        "q1": _line_intersection(off, d, h - t),
        "q2": _line_intersection(off, d, 0.0),
        "q3": np.array([OUTER_RADIUS_M, 0.0]),
    }


def _collision_hulls(k: dict[str, np.ndarray]) -> list[Hull]:
    """The top plate as one convex disc plus, per sector, one wall and one rim wedge."""
    top = np.array([k["q0"], k["q1"], k["p1"], k["p0"]])
    wall = np.array([k["q1"], k["q2"], k["p2"], k["p1"]])
    rim = np.array([k["q2"], k["q3"], k["p3"], k["p2"]])
    hulls = [revolved_sector_hull(top, 0.0, 2 * np.pi, VISUAL_SEGMENTS + 1)]
    step = 2 * np.pi / COLLISION_SECTORS
    for i in range(COLLISION_SECTORS):
        a0, a1 = i * step, (i + 1) * step
        hulls.append(revolved_sector_hull(wall, a0, a1, 3))
        hulls.append(revolved_sector_hull(rim, a0, a1, 3))
    return hulls


def bracket(cup_radius_m: float) -> PartGeometry:
    """The 161 mm strut bracket.

    Suction sites: the top plate's centre (normal +z) and, for a bracket lying
    upside down, the underside of the top plate inside the hollow (normal −z):
    the cup reaches it through the 130 mm opening. (Seed 001 reports upside-down
    parts and leaves them; that is a policy's choice, the geometry allows it.)
    """
    k = bracket_profile()
    profile = np.array([k["q0"], k["q1"], k["q2"], k["q3"], k["p3"], k["p2"], k["p1"], k["p0"]])
    vertices, faces = revolve(profile, VISUAL_SEGMENTS)
    sites, normals = keep_sites_that_fit(
        np.array([[0.0, 0.0, HEIGHT_M], [0.0, 0.0, HEIGHT_M - THICKNESS_M]]),
        np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]),
        np.array([TOP_RADIUS_M, float(k["q1"][0])]),
        cup_radius_m,
    )
    return make_part(
        name="bracket",
        vertices=vertices,
        faces=faces,
        hulls=_collision_hulls(k),
        sites=sites,
        normals=normals,
        rgba=RGBA,
        symmetric_about_z=True,
        source="builtin:bracket",
    )
