"""The registry of built-in parametric parts and the three convex prisms.

``cuboid``, ``cube`` and ``octagonal_prism`` are the objects of a U-Net
bin-picking paper; ``bracket`` and ``hinge_plate`` live in their own modules.
Every part is built in metres and recentred on its centre of mass; z is its
main face normal.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.sim.parts.bracket import bracket
from binpick.cell.sim.parts.geometry import PartGeometry, keep_sites_that_fit, make_part
from binpick.cell.sim.parts.hinge_plate import hinge_plate
from binpick.cell.sim.parts.primitives import prism, regular_polygon

CUBOID_SIZE_M = (0.060, 0.040, 0.035)  # x, y, z
CUBE_EDGE_M = 0.040
OCTAGON_ACROSS_FLATS_M = 0.080
OCTAGON_HEIGHT_M = 0.040


def _prism_sites(
    polygon_xy: np.ndarray, height_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face-centre sites of a convex prism centred at the origin.

    ``polygon_xy`` (N,2) is counter-clockwise and contains the origin; the
    prism spans z in [-h/2, h/2]. Returns (N+2,3) points, (N+2,3) outward
    normals and (N+2,) clearances: the radius of the largest disc centred at
    each point that stays on its face (caps: the origin's distance to the
    nearest edge; sides: half the smaller of edge length and height).
    """
    p = np.asarray(polygon_xy, dtype=np.float64)
    edge = np.roll(p, -1, axis=0) - p
    length = np.linalg.norm(edge, axis=1)
    out = np.column_stack([edge[:, 1], -edge[:, 0]]) / length[:, None]
    mid = p + 0.5 * edge
    cap_clear = float(np.min(np.einsum("ij,ij->i", mid, out)))
    half = 0.5 * height_m
    points = [[0, 0, half], [0, 0, -half]] + [[m[0], m[1], 0.0] for m in mid]
    normals = [[0, 0, 1], [0, 0, -1]] + [[o[0], o[1], 0.0] for o in out]
    clear = [cap_clear, cap_clear] + [0.5 * min(le, height_m) for le in length]
    return np.array(points, float), np.array(normals, float), np.array(clear)


def _convex_prism_part(
    name: str,
    polygon_xy: np.ndarray,
    height_m: float,
    rgba: tuple[float, float, float, float],
    symmetric_about_z: bool,
    cup_radius_m: float,
) -> PartGeometry:
    """A convex prism part: its own mesh is its single collision hull."""
    vertices, faces = prism(polygon_xy, -0.5 * height_m, 0.5 * height_m)
    points, normals, clear = _prism_sites(polygon_xy, height_m)
    sites, normals = keep_sites_that_fit(points, normals, clear, cup_radius_m)
    return make_part(
        name=name,
        vertices=vertices,
        faces=faces,
        hulls=[(vertices, faces)],
        sites=sites,
        normals=normals,
        rgba=rgba,
        symmetric_about_z=symmetric_about_z,
        source=f"builtin:{name}",
    )


def _rectangle(sx: float, sy: float) -> np.ndarray:
    """(4,2) counter-clockwise rectangle centred at the origin."""
    return np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) * 0.5


def cuboid(cup_radius_m: float) -> PartGeometry:
    """60 x 40 x 35 mm blue plastic block; the 60 x 40 face is normal to z."""
    sx, sy, sz = CUBOID_SIZE_M
    rgba = (0.15, 0.36, 0.72, 1.0)
    return _convex_prism_part("cuboid", _rectangle(sx, sy), sz, rgba, False, cup_radius_m)


def cube(cup_radius_m: float) -> PartGeometry:
    """40 mm red cube."""
    e = CUBE_EDGE_M
    rgba = (0.80, 0.18, 0.14, 1.0)
    return _convex_prism_part("cube", _rectangle(e, e), e, rgba, False, cup_radius_m)


def octagonal_prism(cup_radius_m: float) -> PartGeometry:
    """Green octagonal prism, 80 mm across flats, 40 mm tall; flats face ±x and ±y.

    Counted as symmetric about z (8-fold: close enough for grasping).
    """
    poly = regular_polygon(8, OCTAGON_ACROSS_FLATS_M)
    return _convex_prism_part(
        "octagonal_prism", poly, OCTAGON_HEIGHT_M, (0.20, 0.58, 0.30, 1.0), True, cup_radius_m
    )


BUILTIN_PARTS: dict[str, Callable[[float], PartGeometry]] = {
    "bracket": bracket,
    "cuboid": cuboid,
    "cube": cube,
    "octagonal_prism": octagonal_prism,
    "hinge_plate": hinge_plate,
}


def builtin_part_names() -> tuple[str, ...]:
    """Names of the built-in parts, sorted."""
    return tuple(sorted(BUILTIN_PARTS))
