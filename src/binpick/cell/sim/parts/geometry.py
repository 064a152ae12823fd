"""The part value type, :class:`PartGeometry`, and the helper that builds one.

Frames and units: every array is in the *part frame*, metres. Its origin is the
centre of mass of the solid (uniform density); for built-in parts its z axis is
the part's "up" / main face normal, for imported meshes the mesh's own axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

Hull = tuple[np.ndarray, np.ndarray]
"""One convex collision piece: vertices (n,3) float64 m, faces (m,3) int32."""


@dataclass(frozen=True)
class PartGeometry:
    """Everything the simulated cell needs to know about one part's shape.

    Attributes:
        name: ``"bracket"`` for built-ins, the mesh file stem for imports.
        visual_vertices: (V,3) float64, metres, part frame.
        visual_faces: (F,3) int32, outward-facing (counter-clockwise seen from
            outside) triangles of a watertight surface.
        collision_hulls: convex pieces ``(vertices (n,3) float64, faces (m,3)
            int32)``, part frame, outward faces; their union approximates the solid.
        suction_sites: (S,3) float64 points on the surface where a suction cup
            of the requested radius sits flat, part frame. S may be 0.
        suction_normals: (S,3) float64 outward unit surface normals at the sites.
        rgba: colour, each channel in [0, 1].
        symmetric_about_z: the part looks the same after any rotation about its
            z axis (as far as grasping is concerned), so yaw errors can be ignored.
        source: ``"builtin:<name>"`` or ``"file:<abs path>#sha256=<hex>[;scale=s]"``.
    """

    name: str
    visual_vertices: np.ndarray
    visual_faces: np.ndarray
    collision_hulls: tuple[Hull, ...]
    suction_sites: np.ndarray
    suction_normals: np.ndarray
    rgba: tuple[float, float, float, float]
    symmetric_about_z: bool
    source: str

    def extent_m(self) -> np.ndarray:
        """(3,) float64 size of the visual mesh's axis-aligned bounding box, metres."""
        v = self.visual_vertices
        return v.max(axis=0) - v.min(axis=0)


def frozen_array(a: np.ndarray, dtype: type) -> np.ndarray:
    """Return a C-contiguous read-only copy of ``a`` with the given dtype."""
    out = np.array(a, dtype=dtype, copy=True, order="C")
    out.setflags(write=False)
    return out


def center_of_mass(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3,) centre of mass of the closed solid bounded by (V,3) ``vertices`` and (F,3) ``faces``."""
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    return np.asarray(mesh.center_mass, dtype=np.float64)


def make_part(
    *,
    name: str,
    vertices: np.ndarray,
    faces: np.ndarray,
    hulls: list[Hull] | tuple[Hull, ...],
    sites: np.ndarray,
    normals: np.ndarray,
    rgba: tuple[float, float, float, float],
    symmetric_about_z: bool,
    source: str,
    recentre: bool = True,
) -> PartGeometry:
    """Build a frozen :class:`PartGeometry` whose origin is the solid's centre of mass.

    All inputs share one frame (metres); with ``recentre`` the visual mesh's
    centre of mass is subtracted from the vertices, the hulls and the sites.
    ``sites`` and ``normals`` are (S,3); normals are renormalised to unit length.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    shift = center_of_mass(vertices, faces) if recentre else np.zeros(3)
    sites = np.asarray(sites, dtype=np.float64).reshape(-1, 3)
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if len(normals):
        normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    frozen_hulls = tuple(
        (frozen_array(np.asarray(hv) - shift, np.float64), frozen_array(hf, np.int32))
        for hv, hf in hulls
    )
    return PartGeometry(
        name=name,
        visual_vertices=frozen_array(vertices - shift, np.float64),
        visual_faces=frozen_array(faces, np.int32),
        collision_hulls=frozen_hulls,
        suction_sites=frozen_array(sites - shift, np.float64),
        suction_normals=frozen_array(normals, np.float64),
        rgba=tuple(float(c) for c in rgba),  # type: ignore[arg-type]
        symmetric_about_z=bool(symmetric_about_z),
        source=source,
    )


def keep_sites_that_fit(
    points: np.ndarray, normals: np.ndarray, clearances_m: np.ndarray, cup_radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Keep the candidate sites whose flat clearance radius fits the cup.

    ``points``/``normals`` are (S,3); ``clearances_m`` (S,) is the radius of the
    largest flat disc centred at each point. Returns the kept (K,3) points and normals.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    keep = np.asarray(clearances_m, dtype=np.float64) >= cup_radius_m - 1e-9
    return points[keep], normals[keep]
