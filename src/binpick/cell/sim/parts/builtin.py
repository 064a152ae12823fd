"""The registry of built-in parametric parts and the convex prisms.

``cuboid``, ``cube`` and ``octagonal_prism`` are the objects of a U-Net
bin-picking paper; ``bracket`` and ``hinge_plate`` live in their own modules.
``shaver_handle``, ``tin_can`` and ``soap_bar`` are household objects for the
parallel-jaw gripper (seed 003 grasps a shaver and a bottle): a long thin bar
that fits the jaws only crosswise, a round can, a block. Every part is built in
metres and recentred on its centre of mass; z is its main face normal.

The jaw parts' names sort after the first five on purpose: photo sessions take
the first non-target names in sorted order as interferents, so those stay the same.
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
SHAVER_HANDLE_SIZE_M = (0.120, 0.016, 0.016)  # x (long axis), y, z
SHAVER_HANDLE_CHAMFER_M = 0.003  # on the four long edges: a handle, not a sharp bar
TIN_CAN_DIAMETER_M = 0.040
TIN_CAN_HEIGHT_M = 0.060
TIN_CAN_SIDES = 32
SOAP_BAR_SIZE_M = (0.060, 0.040, 0.030)
SOAP_BAR_CHAMFER_M = 0.008  # on the four vertical edges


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


def _chamfered_rectangle(sx: float, sy: float, c: float) -> np.ndarray:
    """(8,2) counter-clockwise ``sx`` x ``sy`` rectangle centred at 0 with its corners cut by ``c``."""
    hx, hy = sx / 2, sy / 2
    return np.array([[-hx + c, -hy], [hx - c, -hy], [hx, -hy + c], [hx, hy - c],
                     [hx - c, hy], [-hx + c, hy], [-hx, hy - c], [-hx, -hy + c]])


def shaver_handle(cup_radius_m: float) -> PartGeometry:
    """120 x 16 x 16 mm grey bar along x, long edges chamfered 3 mm (a shaver's handle).

    Narrower than a 30 mm cup everywhere: a jaw part. Grasped across (16 mm) it fits the
    jaws; along its length (120 mm) it does not.
    """
    length, sy, sz = SHAVER_HANDLE_SIZE_M
    # Extrude the chamfered cross-section (y, z) along x: build along z, then rotate the
    # axes cyclically (x, y, z) -> (y, z, x), a proper rotation, so faces stay outward.
    section = _chamfered_rectangle(sy, sz, SHAVER_HANDLE_CHAMFER_M)
    v, f = prism(section, -0.5 * length, 0.5 * length)
    points, normals, clear = _prism_sites(section, length)
    to_part = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # part = to_part @ build
    v, points, normals = v @ to_part.T, points @ to_part.T, normals @ to_part.T
    sites, normals = keep_sites_that_fit(points, normals, clear, cup_radius_m)
    return make_part(name="shaver_handle", vertices=v, faces=f, hulls=[(v, f)], sites=sites, normals=normals,
                     rgba=(0.62, 0.64, 0.68, 1.0), symmetric_about_z=False, source="builtin:shaver_handle")


def tin_can(cup_radius_m: float) -> PartGeometry:
    """Ø 40 x 60 mm can (a 32-sided prism), axis along z: rolls when it lies on its side."""
    poly = regular_polygon(TIN_CAN_SIDES, TIN_CAN_DIAMETER_M)
    return _convex_prism_part("tin_can", poly, TIN_CAN_HEIGHT_M, (0.85, 0.62, 0.12, 1.0), True, cup_radius_m)


def soap_bar(cup_radius_m: float) -> PartGeometry:
    """60 x 40 x 30 mm white block, vertical edges chamfered 8 mm; the 60 x 40 face is normal to z."""
    sx, sy, sz = SOAP_BAR_SIZE_M
    poly = _chamfered_rectangle(sx, sy, SOAP_BAR_CHAMFER_M)
    return _convex_prism_part("soap_bar", poly, sz, (0.88, 0.86, 0.80, 1.0), False, cup_radius_m)


BUILTIN_PARTS: dict[str, Callable[[float], PartGeometry]] = {
    "bracket": bracket,
    "cuboid": cuboid,
    "cube": cube,
    "octagonal_prism": octagonal_prism,
    "hinge_plate": hinge_plate,
    "shaver_handle": shaver_handle,
    "tin_can": tin_can,
    "soap_bar": soap_bar,
}
JAW_ONLY_PARTS: frozenset[str] = frozenset({"shaver_handle"})  # no face a 30 mm cup fits on


def builtin_part_names() -> tuple[str, ...]:
    """Names of the built-in parts, sorted."""
    return tuple(sorted(BUILTIN_PARTS))
