"""Find places on an arbitrary closed mesh where a suction cup sits flat.

A site is a point of a flat region (a trimesh *facet*, i.e. a group of
adjacent coplanar triangles, or a single large triangle) such that a disc of
the cup radius centred there lies entirely on that region. Inside each region
the candidate is the area-weighted centroid if the disc fits there, else the
point farthest from the region's boundary (found on a grid, then refined).
A candidate is accepted when its distance to the region boundary (outer edge
and any holes) is at least the cup radius and ``circle_points`` points on the
cup's rim all lie on the region's triangles. Units: metres.
"""

from __future__ import annotations

import numpy as np
import trimesh

_TOL_M = 1e-7  # boundary tolerance for "on the region"
_GRID = 40  # grid points along the longer side of a region's bounding box


SITE_MARGIN_M = 0.003  # clearance beyond the cup radius wanted at a region's centroid


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) spanning the plane perpendicular to unit ``normal``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def points_in_triangles(points: np.ndarray, tris: np.ndarray, tol: float = _TOL_M) -> np.ndarray:
    """(N,) bool: is each 2D point (N,2) inside (or within ``tol`` of) any triangle of (K,3,2)?"""
    inside = np.zeros(len(points), dtype=bool)
    for start in range(0, len(tris), 512):
        t = tris[start : start + 512]
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, ac = b - a, c - a
        area2 = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
        sign = np.where(area2 >= 0, 1.0, -1.0)
        ok = np.ones((len(points), len(t)), dtype=bool)
        for p, q in ((a, b), (b, c), (c, a)):
            e = q - p
            length = np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)
            rx, ry = points[:, None, 0] - p[:, 0], points[:, None, 1] - p[:, 1]
            cross = e[:, 0] * ry - e[:, 1] * rx
            ok &= cross * sign / length >= -tol
        inside |= ok.any(axis=1)
    return inside


def distance_to_segments(points: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray) -> np.ndarray:
    """(N,) distance of 2D points (N,2) to the nearest of the segments (E,2)-(E,2)."""
    d = seg_b - seg_a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    rel = points[:, None, :] - seg_a[None]
    s = np.clip(np.einsum("nej,ej->ne", rel, d) / dd, 0.0, 1.0)
    closest = seg_a[None] + s[..., None] * d[None]
    return np.sqrt(((points[:, None, :] - closest) ** 2).sum(axis=2)).min(axis=1)


def _grid(lo: np.ndarray, hi: np.ndarray, n_long: int) -> np.ndarray:
    """Grid points (M,2) covering the box [lo, hi], about ``n_long`` along its longer side."""
    step = max(float((hi - lo).max()) / n_long, 1e-9)
    xs = np.arange(lo[0] + 0.5 * step, hi[0], step)
    ys = np.arange(lo[1] + 0.5 * step, hi[1], step)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    return np.column_stack([gx.ravel(), gy.ravel()])


def disc_centre_2d(
    tris: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray, radius: float, circle_points: int = 12
) -> np.ndarray | None:
    """Centre (2,) of a disc of ``radius`` lying on the region, or None.

    ``tris`` (K,3,2) are the region's triangles in its plane; ``seg_a``/``seg_b``
    (E,2) its boundary edges (outer outline and holes).
    """
    flat = tris.reshape(-1, 2)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    candidates = [(area[:, None] * tris.mean(axis=1)).sum(axis=0) / area.sum()]
    pts = _grid(flat.min(axis=0), flat.max(axis=0), _GRID)
    best = None
    for _ in range(2):  # coarse grid, then a finer one around the best point
        pts = pts[points_in_triangles(pts, tris)]
        if len(pts) == 0:
            break
        clear = distance_to_segments(pts, seg_a, seg_b)
        k = int(np.argmax(clear))
        best = pts[k]
        step = float((flat.max(axis=0) - flat.min(axis=0)).max()) / _GRID
        pts = _grid(best - step, best + step, 16)
    if best is not None:
        candidates.append(best)
    ang = np.arange(circle_points) * 2 * np.pi / circle_points
    rim = radius * np.column_stack([np.cos(ang), np.sin(ang)])
    # The centroid wins unless the point farthest from the boundary has clearly
    # more room and the centroid leaves no margin: a cup that exactly fits (a
    # 30 mm cup on a 30 mm stem) seals badly under any pose error.
    if len(candidates) == 2:
        room = distance_to_segments(np.asarray(candidates), seg_a, seg_b)
        if room[0] < radius + SITE_MARGIN_M and room[1] > room[0] + 1e-3:
            candidates = candidates[::-1]
    for c in candidates:
        c = np.asarray(c)
        if not points_in_triangles(c[None], tris)[0]:
            continue
        if distance_to_segments(c[None], seg_a, seg_b)[0] < radius - _TOL_M:
            continue
        if points_in_triangles(c + rim, tris).all():
            return c
    return None


def _regions(mesh: trimesh.Trimesh, min_area: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Flat regions as (face indices, unit normal (3,), area m^2), largest first."""
    regions = []
    in_facet = np.zeros(len(mesh.faces), dtype=bool)
    for idx, normal, area in zip(mesh.facets, mesh.facets_normal, mesh.facets_area):
        in_facet[idx] = True
        regions.append((np.sort(np.asarray(idx)), np.asarray(normal, float), float(area)))
    for f in np.nonzero(~in_facet)[0]:
        normal = np.asarray(mesh.face_normals[f], float)
        regions.append((np.array([f]), normal, float(mesh.area_faces[f])))
    regions = [r for r in regions if r[2] >= min_area]
    regions.sort(key=lambda r: (-r[2], int(r[0][0])))
    return regions


def find_suction_sites(
    vertices: np.ndarray,
    faces: np.ndarray,
    cup_radius_m: float,
    *,
    max_sites: int = 16,
    circle_points: int = 12,
) -> tuple[np.ndarray, np.ndarray]:
    """Suction sites of a closed, outward-oriented mesh, largest flat regions first.

    Args:
        vertices: (V,3) float64, metres.
        faces: (F,3) int, outward-facing triangles.
        cup_radius_m: radius of the cup's flat disc, metres.
        max_sites: at most this many sites are returned (one per region).
        circle_points: rim points checked around each candidate.

    Returns:
        (S,3) points on the surface and (S,3) outward unit normals, S <= max_sites;
        both (0,3) when no flat region fits the cup.
    """
    mesh = trimesh.Trimesh(
        vertices=np.asarray(vertices, float), faces=np.asarray(faces), process=False
    )
    sites: list[np.ndarray] = []
    normals: list[np.ndarray] = []
    for idx, normal, _area in _regions(mesh, np.pi * cup_radius_m**2):
        if len(sites) >= max_sites:
            break
        normal = normal / np.linalg.norm(normal)
        u, v = _plane_basis(normal)
        tri3 = mesh.vertices[mesh.faces[idx]]  # (K,3,3)
        origin = tri3.reshape(-1, 3).mean(axis=0)
        to2d = lambda p: np.stack([(p - origin) @ u, (p - origin) @ v], axis=-1)  # noqa: E731
        edges = np.sort(mesh.faces[idx][:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        uniq, counts = np.unique(edges, axis=0, return_counts=True)
        boundary = uniq[counts == 1]
        centre = disc_centre_2d(
            to2d(tri3),
            to2d(mesh.vertices[boundary[:, 0]]),
            to2d(mesh.vertices[boundary[:, 1]]),
            cup_radius_m,
            circle_points,
        )
        if centre is not None:
            sites.append(origin + centre[0] * u + centre[1] * v)
            normals.append(normal)
    if not sites:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.array(sites), np.array(normals)
