"""Mesh import: validation errors, unit scaling, recentring, CoACD decomposition and its cache."""

from __future__ import annotations

import os
from pathlib import Path

import coacd
import numpy as np
import pytest
import trimesh

from binpick.cell.sim.parts import default_cache_dir, load_part
from binpick.errors import MeshError


def _boom(*args: object, **kwargs: object) -> None:
    raise AssertionError("coacd.run_coacd must not run")


def _assert_same(a, b) -> None:
    np.testing.assert_array_equal(a.visual_vertices, b.visual_vertices)
    np.testing.assert_array_equal(a.visual_faces, b.visual_faces)
    np.testing.assert_array_equal(a.suction_sites, b.suction_sites)
    np.testing.assert_array_equal(a.suction_normals, b.suction_normals)
    assert len(a.collision_hulls) == len(b.collision_hulls)
    for (av, af), (bv, bf) in zip(a.collision_hulls, b.collision_hulls):
        np.testing.assert_array_equal(av, bv)
        np.testing.assert_array_equal(af, bf)


def _mesh_error(path: Path, **kwargs: object) -> str:
    with pytest.raises(MeshError) as info:
        load_part(str(path), cache_dir=path.parent / "cache", **kwargs)
    message = str(info.value)
    assert str(path.resolve()) in message or str(path) in message
    assert "\n" not in message
    return message


def test_non_convex_stl_is_decomposed_and_cached(
    tmp_path, l_shape, write_mesh, monkeypatch, closest_on_surface
) -> None:
    path = write_mesh(l_shape(), "ell.stl")
    cache = tmp_path / "cache"
    part = load_part(str(path), cache_dir=cache)
    assert part.name == "ell" and part.source.startswith(f"file:{path.resolve()}#sha256=")
    assert ";scale" not in part.source
    assert len(part.collision_hulls) >= 2
    hulls = [trimesh.Trimesh(vertices=v, faces=f, process=False) for v, f in part.collision_hulls]
    assert all(h.is_convex and h.volume > 0 for h in hulls)
    visual = trimesh.Trimesh(vertices=part.visual_vertices, faces=part.visual_faces, process=False)
    assert visual.is_watertight
    np.testing.assert_allclose(visual.center_mass, 0.0, atol=1e-6)
    assert sum(h.volume for h in hulls) == pytest.approx(visual.volume, rel=0.35)
    np.testing.assert_allclose(part.extent_m(), [0.080, 0.060, 0.020], atol=1e-9)
    assert len(list(cache.glob("*.npz"))) == 1 and not list(cache.glob(".tmp-*"))
    # sites: the two big L faces (+-z); the 20 mm thick sides are too narrow for a 15 mm cup
    assert sorted(part.suction_normals[:, 2]) == [-1.0, 1.0]
    dist, normal = closest_on_surface(part.visual_vertices, part.visual_faces, part.suction_sites)
    assert dist.max() < 5e-4 and np.all(np.einsum("ij,ij->i", normal, part.suction_normals) > 0.999)

    monkeypatch.setattr(coacd, "run_coacd", _boom)
    _assert_same(part, load_part(str(path), cache_dir=cache))


def test_decomposition_is_deterministic(tmp_path, l_shape, write_mesh) -> None:
    path = write_mesh(l_shape(), "ell.obj")
    first = load_part(str(path), cache_dir=tmp_path / "a")
    _assert_same(first, load_part(str(path), cache_dir=tmp_path / "b"))


def test_corrupt_cache_is_recomputed(tmp_path, l_shape, write_mesh) -> None:
    path = write_mesh(l_shape(), "ell.stl")
    cache = tmp_path / "cache"
    first = load_part(str(path), cache_dir=cache)
    (entry,) = cache.glob("*.npz")
    entry.write_bytes(b"not a zip")
    _assert_same(first, load_part(str(path), cache_dir=cache))
    assert entry.stat().st_size > 100


def test_default_cache_dir_follows_env(tmp_path, l_shape, write_mesh, monkeypatch) -> None:
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "bc"))
    assert default_cache_dir() == tmp_path / "bc" / "convex"
    load_part(str(write_mesh(l_shape(), "ell.stl")))
    assert len(list((tmp_path / "bc" / "convex").glob("*.npz"))) == 1
    monkeypatch.delenv("BINPICK_CACHE")
    assert default_cache_dir() == Path.home() / ".cache" / "binpick" / "convex"


def test_millimetre_file_is_scaled(tmp_path, l_shape, write_mesh) -> None:
    metres = load_part(str(write_mesh(l_shape(), "m.stl")), cache_dir=tmp_path / "c")
    mm = load_part(str(write_mesh(l_shape(1000.0), "mm.stl")), cache_dir=tmp_path / "c")
    assert mm.source.endswith(";scale=0.001")
    np.testing.assert_allclose(mm.extent_m(), metres.extent_m(), atol=1e-9)
    np.testing.assert_allclose(
        np.sort(mm.visual_vertices, axis=0), np.sort(metres.visual_vertices, axis=0), atol=1e-9
    )


def test_convex_mesh_uses_its_hull_without_coacd(tmp_path, write_mesh, monkeypatch) -> None:
    monkeypatch.setattr(coacd, "run_coacd", _boom)
    box = trimesh.creation.box([0.05, 0.04, 0.03])
    box.apply_translation([0.2, 0.1, 0.0])
    part = load_part(str(write_mesh(box, "box.stl")), cache_dir=tmp_path / "cache")
    assert len(part.collision_hulls) == 1 and not (tmp_path / "cache").exists()
    np.testing.assert_allclose(part.visual_vertices.mean(axis=0), 0.0, atol=1e-9)
    assert len(part.suction_sites) == 6
    assert not part.symmetric_about_z


def test_scene_of_several_meshes_is_concatenated(tmp_path, write_mesh) -> None:
    left = trimesh.creation.box([0.03] * 3)
    right = trimesh.creation.box([0.03] * 3).apply_translation([0.05, 0, 0])
    scene = trimesh.Scene([left, right])
    part = load_part(str(write_mesh(scene, "pair.obj")), cache_dir=tmp_path / "cache")
    np.testing.assert_allclose(part.extent_m(), [0.08, 0.03, 0.03], atol=1e-9)
    assert len(part.collision_hulls) >= 2


def test_small_part_without_sites_still_loads(tmp_path, write_mesh) -> None:
    path = write_mesh(trimesh.creation.box([0.01] * 3), "tiny.stl")
    part = load_part(str(path), cache_dir=tmp_path)
    assert part.suction_sites.shape == (0, 3) and part.suction_normals.shape == (0, 3)


def test_not_watertight(write_mesh) -> None:
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    box.update_faces(np.arange(len(box.faces)) != 0)
    message = _mesh_error(write_mesh(box, "open.stl"))
    assert "not watertight" in message and "open or non-manifold edges" in message


@pytest.mark.parametrize(
    "filename, content",
    [
        ("junk.stl", os.urandom(1000)),
        ("junk.obj", b"v 1 2\nf 1 2 3\nzz\n"),
        ("junk.stl", b"hello\nworld\n"),
    ],
)
def test_unreadable(tmp_path, filename: str, content: bytes) -> None:
    path = tmp_path / filename
    path.write_bytes(content)
    _mesh_error(path)


@pytest.mark.parametrize(
    "filename, content", [("empty.obj", b"# nothing here\n"), ("empty.stl", bytes(84))]
)
def test_empty(tmp_path, filename: str, content: bytes) -> None:
    path = tmp_path / filename
    path.write_bytes(content)
    assert "no triangles" in _mesh_error(path)


def test_missing_file(tmp_path) -> None:
    assert "does not exist" in _mesh_error(tmp_path / "nope.stl")


def test_zero_volume(tmp_path) -> None:
    v = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], float)
    sheet = trimesh.Trimesh(vertices=v, faces=[[0, 1, 2], [0, 2, 1]], process=False)
    path = tmp_path / "sheet.obj"
    sheet.export(path)
    assert "no volume" in _mesh_error(path)


@pytest.mark.parametrize(
    "size, label", [(0.5, "500.0 mm"), (2000.0, "2000.0 mm"), (0.002, "2.0 mm"), (1.5, "1.5 mm")]
)
def test_absurd_size(write_mesh, size: float, label: str) -> None:
    message = _mesh_error(write_mesh(trimesh.creation.box([size, size / 2, size / 2]), "odd.stl"))
    assert label in message and "5 mm to 400 mm" in message
