"""The generic flat-region suction-site finder."""

from __future__ import annotations

import numpy as np
import trimesh

from binpick.cell.sim.parts import find_suction_sites
from binpick.cell.sim.parts.hinge_plate import HOLE_RADIUS_M, HOLE_X_M, visual_mesh
from binpick.cell.sim.parts.suction_sites import distance_to_segments, points_in_triangles


def test_box_faces_give_their_centres() -> None:
    half = np.array([0.030, 0.020, 0.0175])
    box = trimesh.creation.box(2 * half)
    sites, normals = find_suction_sites(box.vertices, box.faces, 0.015)
    assert len(sites) == 6
    np.testing.assert_allclose(sites, normals * (np.abs(normals) @ half)[:, None], atol=1e-12)
    # largest regions first: 60 x 40 (z), then 60 x 35 (y), then 40 x 35 (x)
    expected = [[0, 0, 1]] * 2 + [[0, 1, 0]] * 2 + [[1, 0, 0]] * 2
    np.testing.assert_allclose(np.abs(normals), expected, atol=1e-12)


def test_narrow_faces_are_rejected() -> None:
    box = trimesh.creation.box([0.06, 0.04, 0.025])  # the 25 mm tall sides cannot hold a 30 mm cup
    _, normals = find_suction_sites(box.vertices, box.faces, 0.015)
    np.testing.assert_allclose(np.abs(normals), [[0, 0, 1]] * 2, atol=1e-12)


def test_thin_l_face_uses_the_point_farthest_from_its_edges() -> None:
    # thin L: its centroid (33, 33) mm lies outside the face, so the finder must search for a spot
    outline = np.array([[0, 0], [100, 0], [100, 22], [22, 22], [22, 100], [0, 100]], float) * 1e-3
    tri = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    mesh = trimesh.creation.extrude_triangulation(outline, tri, 0.01)
    sites, normals = find_suction_sites(mesh.vertices, mesh.faces, 0.010)
    np.testing.assert_allclose(np.abs(normals[:, 2]), 1.0)
    tris2d = outline[tri]
    edges_a, edges_b = outline, np.roll(outline, -1, axis=0)
    assert points_in_triangles(sites[:, :2], tris2d, tol=0.0).all()
    assert distance_to_segments(sites[:, :2], edges_a, edges_b).min() >= 0.010 - 1e-6
    # the largest flat disc on this L (at its inner corner) has a 12.9 mm radius
    assert len(find_suction_sites(mesh.vertices, mesh.faces, 0.0135)[0]) == 0


def test_holes_are_avoided() -> None:
    v, f = visual_mesh()
    sites, normals = find_suction_sites(v, f, 0.015)
    assert len(sites) == 2 and sorted(normals[:, 2]) == [-1.0, 1.0]
    for hx in HOLE_X_M:
        assert np.all(np.hypot(sites[:, 0] - hx, sites[:, 1]) >= 0.015 + HOLE_RADIUS_M - 1e-6)
    # a cup just smaller than the gap between the holes still fits; a larger one does not
    assert len(find_suction_sites(v, f, 0.030)[0]) == 2
    assert len(find_suction_sites(v, f, 0.036)[0]) == 0


def test_curved_mesh_has_no_site_and_max_sites_caps() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    sites, normals = find_suction_sites(sphere.vertices, sphere.faces, 0.015)
    assert sites.shape == (0, 3) and normals.shape == (0, 3)
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    assert len(find_suction_sites(box.vertices, box.faces, 0.01, max_sites=3)[0]) == 3


def test_single_large_triangle_counts() -> None:
    tet = trimesh.Trimesh(
        vertices=[[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0, 0, 0.2]],
        faces=[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    assert tet.volume > 0
    sites, normals = find_suction_sites(tet.vertices, tet.faces, 0.02)
    assert len(sites) == 4
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)


def test_2d_helpers() -> None:
    tris = np.array([[[0, 0], [1, 0], [0, 1]]], float)
    inside = points_in_triangles(np.array([[0.2, 0.2], [0.8, 0.8], [1.0, 0.0]]), tris)
    assert inside.tolist() == [True, False, True]
    d = distance_to_segments(np.array([[0.5, 1.0]]), np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]))
    np.testing.assert_allclose(d, [1.0])
