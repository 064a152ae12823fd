"""Parts from a user's STL file, not designed into the cell, are dropped, seen and picked."""

import numpy as np
import trimesh

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.bench.oracle import OracleConfig, run_oracle


def _ridge_block_mm(path):
    """A stepped block in millimetres: an 80×60×20 base with a 50 mm wide, 15 mm high ridge
    along it (a profile extruded 60 mm). Not convex; its faces are wide enough for the cup."""
    outline = np.array([[-40, 0], [40, 0], [40, 20], [25, 20], [25, 35], [-25, 35], [-25, 20], [-40, 20]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 6], [0, 6, 7], [6, 3, 4], [6, 4, 5]])
    mesh = trimesh.creation.extrude_triangulation(outline, tris, 60.0)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    assert mesh.is_watertight and not mesh.is_convex
    mesh.export(path)
    return path


def test_oracle_picks_parts_loaded_from_an_unseen_stl(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    stl = _ridge_block_mm(tmp_path / "ridge_block.stl")
    cell = SimCell(SimCellConfig(parts=(str(stl),), n_parts=5, seed=0))
    geo = next(iter(cell.part_types.values()))
    assert len(geo.collision_hulls) >= 2  # decomposed: the T is not convex
    assert 0.079 < geo.extent_m().max() < 0.081  # millimetres detected and scaled
    vis, _ = cell.visibility("overhead")
    assert sum(v.visible_px > 0 for v in vis.values()) >= 3
    report = run_oracle(cell, cell, OracleConfig())
    assert report.picked >= 3
    assert report.success_rate >= 0.6
    assert cell.safety_counters()["workspace_violations"] == 0
