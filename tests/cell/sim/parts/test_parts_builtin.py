"""Built-in parametric parts: shape, hulls, frames, suction sites, naming."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from binpick.cell.sim.parts import PartGeometry, builtin_part_names, load_part
from binpick.cell.sim.parts.builtin import BUILTIN_PARTS, JAW_ONLY_PARTS
from binpick.errors import ConfigError, UnknownNameError

CONVEX = {"cuboid", "cube", "octagonal_prism", "shaver_handle", "tin_can", "soap_bar"}
NAMES = builtin_part_names()


@pytest.fixture(scope="module")
def parts() -> dict[str, PartGeometry]:
    return {name: load_part(name) for name in NAMES}


def _visual(p: PartGeometry) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=p.visual_vertices, faces=p.visual_faces, process=False)


def _in_any_hull(p: PartGeometry, point: np.ndarray) -> bool:
    for v, f in p.collision_hulls:
        h = trimesh.Trimesh(vertices=v, faces=f, process=False)
        plane_d = np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])
        if (h.face_normals @ point - plane_d).max() <= 0:
            return True
    return False


def test_names() -> None:
    assert set(NAMES) == {"bracket", "cuboid", "cube", "octagonal_prism", "hinge_plate",
                          "shaver_handle", "tin_can", "soap_bar"}
    assert list(NAMES) == sorted(NAMES)
    # photo sessions' interferents are the first non-target names: the jaw parts come last
    assert list(NAMES[:5]) == sorted({"bracket", "cuboid", "cube", "octagonal_prism", "hinge_plate"})


@pytest.mark.parametrize("name", NAMES)
def test_value_type(parts: dict[str, PartGeometry], name: str) -> None:
    p = parts[name]
    assert p.name == name and p.source == f"builtin:{name}"
    assert p.visual_vertices.dtype == np.float64 and p.visual_vertices.shape[1] == 3
    assert p.visual_faces.dtype == np.int32 and p.visual_faces.shape[1] == 3
    assert p.suction_sites.shape == p.suction_normals.shape and p.suction_sites.shape[1] == 3
    arrays = [p.visual_vertices, p.visual_faces, p.suction_sites, p.suction_normals]
    arrays += [a for hull in p.collision_hulls for a in hull]
    assert all(not a.flags.writeable for a in arrays)
    with pytest.raises(ValueError):
        p.visual_vertices[0, 0] = 1.0
    assert len(p.rgba) == 4 and all(0.0 <= c <= 1.0 for c in p.rgba)


@pytest.mark.parametrize("name", NAMES)
def test_visual_mesh_is_closed_outward_and_centred(
    parts: dict[str, PartGeometry], name: str
) -> None:
    mesh = _visual(parts[name])
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_hulls_are_convex_and_cover_the_part(parts: dict[str, PartGeometry], name: str) -> None:
    p = parts[name]
    hulls = [trimesh.Trimesh(vertices=v, faces=f, process=False) for v, f in p.collision_hulls]
    assert len(hulls) == 1 if name in CONVEX else len(hulls) > 1
    for h in hulls:
        assert h.is_watertight and h.is_convex and h.volume > 0
    ratio = sum(h.volume for h in hulls) / _visual(p).volume
    assert abs(ratio - 1.0) <= (0.02 if name in CONVEX else 0.35)
    # every visual vertex lies in (or within 1 mm of) some hull
    worst = np.full(len(p.visual_vertices), np.inf)
    for h in hulls:
        plane_d = np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])
        outside = (p.visual_vertices @ h.face_normals.T - plane_d).max(axis=1)
        worst = np.minimum(worst, outside)
    assert worst.max() < 1e-3


@pytest.mark.parametrize("name", NAMES)
def test_suction_sites_lie_on_the_surface(
    parts: dict[str, PartGeometry], name: str, closest_on_surface
) -> None:
    p = parts[name] if name not in JAW_ONLY_PARTS else load_part(name, cup_radius_m=0.006)
    assert len(p.suction_sites) >= 1
    np.testing.assert_allclose(np.linalg.norm(p.suction_normals, axis=1), 1.0, atol=1e-9)
    dist, normal = closest_on_surface(p.visual_vertices, p.visual_faces, p.suction_sites)
    assert dist.max() < 5e-4
    assert np.all(np.einsum("ij,ij->i", normal, p.suction_normals) > 0.999)


def test_dimensions(parts: dict[str, PartGeometry]) -> None:
    ext = {name: p.extent_m() * 1000 for name, p in parts.items()}
    np.testing.assert_allclose(ext["bracket"][:2], 161.0, atol=1.0)
    assert 20.0 <= ext["bracket"][2] <= 30.0
    np.testing.assert_allclose(ext["cuboid"], [60, 40, 35], atol=1e-6)
    np.testing.assert_allclose(ext["cube"], [40, 40, 40], atol=1e-6)
    assert ext["octagonal_prism"][0] == pytest.approx(80.0)
    assert ext["octagonal_prism"][2] == pytest.approx(40.0)
    np.testing.assert_allclose(ext["hinge_plate"], [120, 70, 16], atol=1e-6)
    np.testing.assert_allclose(ext["shaver_handle"], [120, 16, 16], atol=1e-6)
    np.testing.assert_allclose(ext["tin_can"], [40, 40, 60], atol=1e-6)
    np.testing.assert_allclose(ext["soap_bar"], [60, 40, 30], atol=1e-6)


def test_jaw_parts_sites() -> None:
    # the handle is too narrow for the default 30 mm cup anywhere; the can only on its ends
    assert load_part("shaver_handle").suction_sites.shape == (0, 3)
    np.testing.assert_allclose(load_part("tin_can").suction_normals, [[0, 0, 1], [0, 0, -1]])
    assert load_part("tin_can").symmetric_about_z and not load_part("shaver_handle").symmetric_about_z
    assert len(load_part("soap_bar").suction_sites) == 4  # top, bottom and the two 44 mm long sides


def test_bracket_is_a_hollow_hat(parts: dict[str, PartGeometry], closest_on_surface) -> None:
    p = parts["bracket"]
    assert p.symmetric_about_z
    # top plate from above, and its underside from inside the hollow (upside-down brackets)
    np.testing.assert_allclose(p.suction_normals, [[0, 0, 1], [0, 0, -1]])
    np.testing.assert_allclose(p.suction_sites[:, :2], 0.0, atol=1e-9)
    assert p.suction_sites[0, 2] == pytest.approx(p.visual_vertices[:, 2].max())
    assert p.suction_sites[1, 2] == pytest.approx(p.visual_vertices[:, 2].max() - 0.003)
    # hollow: the solid is far lighter than its bounding cylinder (sheet metal)
    r, h = 0.0805, p.extent_m()[2]
    assert _visual(p).volume < 0.2 * np.pi * r * r * h
    # the point under the top plate centre, 5 mm above the rim plane, is outside every hull
    assert not _in_any_hull(p, np.array([0.0, 0.0, p.visual_vertices[:, 2].min() + 0.005]))
    assert _in_any_hull(p, p.suction_sites[0] - [0, 0, 0.001])


def test_hinge_plate_holes_are_free(parts: dict[str, PartGeometry]) -> None:
    p = parts["hinge_plate"]
    # the part origin in the build frame (plate underside at z = 0, centred in x and y)
    origin = np.array([-0.060, -0.035, 0.0]) - p.visual_vertices.min(axis=0)
    for hole_x in (-0.040, 0.040):  # hole centres, mid-thickness, in the build frame
        assert not _in_any_hull(p, np.array([hole_x, 0.0, 0.002]) - origin)
        assert _in_any_hull(p, np.array([hole_x + 0.008, 0.0, 0.002]) - origin)
    assert sorted(p.suction_normals[:, 2]) == [-1.0, 1.0]


def test_convex_parts_have_a_site_on_every_face(parts: dict[str, PartGeometry]) -> None:
    assert len(parts["cuboid"].suction_sites) == 6
    assert len(parts["cube"].suction_sites) == 6
    assert len(parts["octagonal_prism"].suction_sites) == 10
    assert parts["octagonal_prism"].symmetric_about_z and not parts["cuboid"].symmetric_about_z


def test_sites_depend_on_cup_radius() -> None:
    # the octagon's 33 mm wide sides are too narrow for a 40 mm cup
    assert len(load_part("octagonal_prism", cup_radius_m=0.020).suction_sites) == 2
    assert len(load_part("cuboid", cup_radius_m=0.018).suction_sites) == 2  # only the 60 x 40 faces
    assert load_part("bracket", cup_radius_m=0.05).suction_sites.shape == (0, 3)


def test_colours_are_distinct(parts: dict[str, PartGeometry]) -> None:
    assert len({p.rgba for p in parts.values()}) == len(parts)


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(UnknownNameError) as info:
        load_part("sprocket")
    message = str(info.value)
    assert "sprocket" in message and "\n" not in message
    for name in NAMES:
        assert name in message


def test_bad_cup_radius() -> None:
    with pytest.raises(ConfigError):
        load_part("cube", cup_radius_m=0.0)


@pytest.mark.parametrize("name", NAMES)
def test_deterministic(name: str) -> None:
    a, b = BUILTIN_PARTS[name](0.015), BUILTIN_PARTS[name](0.015)
    np.testing.assert_array_equal(a.visual_vertices, b.visual_vertices)
    np.testing.assert_array_equal(a.visual_faces, b.visual_faces)
    np.testing.assert_array_equal(a.suction_sites, b.suction_sites)
    assert len(a.collision_hulls) == len(b.collision_hulls)
    for (av, af), (bv, bf) in zip(a.collision_hulls, b.collision_hulls):
        np.testing.assert_array_equal(av, bv)
        np.testing.assert_array_equal(af, bf)


def test_does_not_import_mujoco() -> None:
    code = (
        "import sys, binpick.cell.sim.parts as p; p.load_part('bracket'); "
        "assert 'mujoco' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
