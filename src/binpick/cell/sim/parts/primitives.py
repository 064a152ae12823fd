"""Small watertight mesh builders shared by the built-in parts.

All functions are pure; they return ``(vertices (V,3) float64, faces (F,3) int32)``
with outward-facing triangles, in whatever length unit the inputs use (the
built-ins use metres).
"""

from __future__ import annotations

import numpy as np
import trimesh

from binpick.cell.sim.parts.geometry import Hull


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume enclosed by a closed triangle mesh (positive when faces point outward)."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def _outward(vertices: np.ndarray, faces: np.ndarray) -> Hull:
    """Flip all faces if the mesh's signed volume is negative."""
    faces = np.asarray(faces, dtype=np.int32)
    if signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1].copy()
    return np.asarray(vertices, dtype=np.float64), faces


def prism(polygon_xy: np.ndarray, z0: float, z1: float) -> Hull:
    """Right prism over a CONVEX polygon.

    ``polygon_xy`` is (N,2), counter-clockwise seen from +z; the prism spans
    ``z0 < z1``. Caps are fan-triangulated, so the polygon must be convex.
    """
    p = np.asarray(polygon_xy, dtype=np.float64)
    n = len(p)
    verts = np.vstack(
        [np.column_stack([p, np.full(n, z0)]), np.column_stack([p, np.full(n, z1)])]
    )
    faces: list[tuple[int, int, int]] = []
    for i in range(1, n - 1):
        faces.append((0, i + 1, i))  # bottom, normal -z
        faces.append((n, n + i, n + i + 1))  # top, normal +z
    for i in range(n):
        j = (i + 1) % n
        faces.append((i, j, n + j))
        faces.append((i, n + j, n + i))
    return _outward(verts, np.array(faces, dtype=np.int32))


def box(
    size_xyz: tuple[float, float, float], center: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> Hull:
    """Axis-aligned box with edge lengths ``size_xyz`` centred at ``center`` (12 triangles)."""
    sx, sy, sz = (0.5 * s for s in size_xyz)
    cx, cy, cz = center
    rect = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) + [cx, cy]
    return prism(rect, cz - sz, cz + sz)


def regular_polygon(n: int, across_flats: float) -> np.ndarray:
    """(n,2) counter-clockwise regular n-gon centred at 0; a flat faces +x (and ±y if 4 | n)."""
    r_vertex = 0.5 * across_flats / np.cos(np.pi / n)
    ang = (np.arange(n) + 0.5) * 2 * np.pi / n  # vertices at ±pi/n: a flat faces +x
    return r_vertex * np.column_stack([np.cos(ang), np.sin(ang)])


def revolve(profile_rz: np.ndarray, segments: int) -> Hull:
    """Surface of revolution of a closed (r, z) profile polygon about the z axis.

    ``profile_rz`` is (K,2) with r >= 0; vertices with r == 0 lie on the axis
    and are shared by all segments, so a profile touching the axis gives a
    watertight solid; ``segments`` rings start at angle 0. The orientation of
    ``profile_rz`` does not matter, faces come out outward.
    """
    prof = np.asarray(profile_rz, dtype=np.float64)
    phis = np.arange(segments) * 2 * np.pi / segments
    verts: list[np.ndarray] = []
    ring: list[np.ndarray] = []  # per profile vertex: its vertex index per segment
    for r, z in prof:
        start = sum(len(v) for v in verts)
        if r <= 0.0:
            verts.append(np.array([[0.0, 0.0, z]]))
            ring.append(np.full(segments, start))
        else:
            circle = [r * np.cos(phis), r * np.sin(phis), np.full(segments, z)]
            verts.append(np.column_stack(circle))
            ring.append(start + np.arange(segments))
    faces: list[tuple[int, int, int]] = []
    for a in range(len(prof)):
        ia, ib = ring[a], ring[(a + 1) % len(prof)]
        for k in range(segments):
            k1 = (k + 1) % segments
            for tri in ((ia[k], ib[k], ib[k1]), (ia[k], ib[k1], ia[k1])):
                if len({int(t) for t in tri}) == 3:
                    faces.append(tri)
    return _outward(np.vstack(verts), np.array(faces, dtype=np.int32))


def convex_hull(points: np.ndarray) -> Hull:
    """Convex hull of (N,3) ``points``: (vertices (n,3) float64, outward faces (m,3) int32)."""
    mesh = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    return _outward(np.asarray(mesh.vertices), np.asarray(mesh.faces))


def revolved_sector_hull(
    profile_rz: np.ndarray, phi0: float, phi1: float, samples: int = 3
) -> Hull:
    """Convex hull of a convex (r, z) profile swept from angle ``phi0`` to ``phi1`` (radians).

    The swept solid is sampled at ``samples`` angles (ends included); the hull
    of a sector of a band is slightly fuller than the band (it fills the chord sliver).
    """
    prof = np.asarray(profile_rz, dtype=np.float64)
    phis = np.linspace(phi0, phi1, samples)
    pts = [
        np.column_stack([prof[:, 0] * np.cos(p), prof[:, 0] * np.sin(p), prof[:, 1]]) for p in phis
    ]
    return convex_hull(np.vstack(pts))
