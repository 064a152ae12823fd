"""`binpick bench compare`: the same bins for every recipe, random mesh parts, the JSON's keys, resuming."""

import dataclasses
import json

import numpy as np
import pytest

from binpick.bench.compare import CompareConfig, compare_bins, run_compare
from binpick.bench.compare_tables import markdown_tables, write_bench_report
from binpick.bench.mesh_parts import MESH_KINDS, random_mesh_parts
from binpick.errors import ConfigError, UnknownNameError

KEYS = {"success_rate", "clearance", "picks_per_hour", "onboarding_s", "manual_labels", "perception_ms", "attempts"}


def test_random_meshes_are_deterministic_watertight_and_pickable(tmp_path):
    import trimesh

    from binpick.cell.sim.parts import load_part

    a = random_mesh_parts(tmp_path / "a", 3, seed=4)
    b = random_mesh_parts(tmp_path / "b", 3, seed=4)
    c = random_mesh_parts(tmp_path / "c", 3, seed=5)
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]
    assert [p.read_bytes() for p in a] != [p.read_bytes() for p in c]
    assert [p.stem.split("_", 2)[2] for p in a] == list(MESH_KINDS)
    for p in a:
        mesh = trimesh.load(p)
        assert mesh.is_watertight
        assert 0.015 <= float(np.max(mesh.extents)) <= 0.085
        assert len(load_part(str(p), cup_radius_m=0.015).suction_sites) > 0


def test_every_drawn_mesh_has_a_face_for_the_cup(tmp_path):
    from binpick.cell.sim.parts import load_part

    for seed in range(6):  # seed 1 once drew a puck of clustered corners, too narrow for the cup
        for p in random_mesh_parts(tmp_path / str(seed), 3, seed=seed):
            assert len(load_part(str(p), cup_radius_m=0.015).suction_sites) > 0, p.name


def test_every_group_gets_its_bins_with_the_lights_in_turn():
    cfg = CompareConfig(bins_per_part=2, mixture_bins=3)
    bins = compare_bins(cfg, ("m1.stl", "m2.stl"))
    by_group = {g: [b for b in bins if b.group == g] for g in ("a", "b", "c", "jaw", "jaw_mixed")}
    assert len(by_group["a"]) == 2 * len(cfg.suction_parts)
    assert len(by_group["b"]) == 3 and all(b.parts == cfg.suction_parts for b in by_group["b"])
    assert [b.parts for b in by_group["c"]] == [("m1.stl",), ("m1.stl",), ("m2.stl",), ("m2.stl",)]
    assert {b.light for b in by_group["b"]} == {"strong", "weak", "mixed"}
    assert len({b.seed for b in bins}) == len(bins)  # every bin its own scene
    assert compare_bins(cfg, ("m1.stl", "m2.stl")) == bins  # the same bins for every recipe and run


def test_bad_settings_fail_in_one_line():
    with pytest.raises(UnknownNameError, match="binpick"):
        CompareConfig(recipes=("nope",))
    with pytest.raises(ConfigError, match="n_parts"):
        CompareConfig(n_parts=0)
    with pytest.raises(ConfigError, match="recipe:key=value"):
        CompareConfig(recipe_overrides=("binpick",))
    with pytest.raises(UnknownNameError, match="seal.min_score"):
        CompareConfig(recipe_overrides=("binpick:seal.nope=1",))
    assert CompareConfig(recipe_overrides=("binpick:seal.min_score=0.6",)).recipe_config("binpick").seal.min_score == 0.6


def test_a_bad_part_fails_before_any_bin(tmp_path):
    from binpick.errors import MeshError

    with pytest.raises(MeshError, match="does not exist"):
        run_compare(CompareConfig(recipes=("binpick",), parts=(str(tmp_path / "nope.stl"),)), tmp_path)
    assert not (tmp_path / "meshes").exists()


def test_compare_writes_every_column_and_resumes(tmp_path, monkeypatch):
    """binpick alone on tiny bins: the JSON has every key per group and over all; a run given its own
    partial record does no bin again and gives the same numbers."""
    pytest.importorskip("mujoco")
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    from binpick.wiring.camera_models import CameraModelsConfig

    cfg = CompareConfig(recipes=("binpick",), suction_parts=("cube",), n_parts=2, bins_per_part=1,
                        mixture_bins=1, random_meshes=1, seed=3, cameras=CameraModelsConfig(models="truth"))
    partials = []
    result = run_compare(cfg, tmp_path, on_cell=partials.append)
    groups = result["recipes"]["binpick"]
    assert set(groups) == {"a", "b", "c", "all"}  # binpick has no jaw groups, and says so
    assert set(result["skipped"]["binpick"]) == {"jaw", "jaw_mixed"}
    for g, v in groups.items():
        assert KEYS <= set(v), g
        assert v["onboarding_s"] == 0.0 and v["manual_labels"] == 0
    assert groups["all"]["attempts"] == sum(groups[g]["attempts"] for g in "abc")
    assert groups["all"]["bins"] == 3
    assert result["records"] and {r["group"] for r in result["records"]} == {"a", "b", "c"}
    md = markdown_tables(result)
    assert "| binpick | **all** |" in md
    md_path, page = write_bench_report(result, tmp_path, "cmp")
    assert page.read_text().count("<svg") >= 3
    said = []
    again = run_compare(cfg, tmp_path, say=said.append, resume=json.loads(json.dumps(partials[-1])))
    assert not any("seed" in m for m in said)  # nothing ran again
    assert again["recipes"]["binpick"]["all"] == groups["all"]
