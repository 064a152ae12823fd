"""Shared helpers for the part-library tests (exposed as fixtures: importlib import mode)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import trimesh


def _closest_on_surface(
    vertices: np.ndarray, faces: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each (N,3) point: distance to the mesh surface and the nearest face's unit normal."""
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    tris = mesh.triangles
    dist, nrm = [], []
    for p in np.asarray(points).reshape(-1, 3):
        closest = trimesh.triangles.closest_point(tris, np.tile(p, (len(tris), 1)))
        d = np.linalg.norm(closest - p, axis=1)
        k = int(np.argmin(d))
        dist.append(d[k])
        nrm.append(mesh.face_normals[k])
    return np.array(dist), np.array(nrm).reshape(-1, 3)


@pytest.fixture
def closest_on_surface() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    return _closest_on_surface


def _l_shape(scale: float = 1.0) -> trimesh.Trimesh:
    """A non-convex L-shaped solid, 80 x 60 x 20 mm, 35 mm wide arms (metres, times ``scale``)."""
    outline = np.array([[0, 0], [80, 0], [80, 35], [35, 35], [35, 60], [0, 60]], float) * 1e-3
    tri = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    mesh = trimesh.creation.extrude_triangulation(outline, tri, 0.020)
    mesh.apply_scale(scale)
    return mesh


@pytest.fixture
def l_shape() -> Callable[[float], trimesh.Trimesh]:
    return _l_shape


@pytest.fixture
def write_mesh(tmp_path: Path) -> Callable[[trimesh.Trimesh, str], Path]:
    def _write(mesh: trimesh.Trimesh, filename: str) -> Path:
        path = tmp_path / filename
        mesh.export(path)
        return path

    return _write
