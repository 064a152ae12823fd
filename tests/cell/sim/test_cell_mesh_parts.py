"""Parts from a user's STL file, not designed into the cell, are dropped, seen and picked."""

import numpy as np
import trimesh

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.control.oracle import OracleConfig, run_oracle


def _t_block_mm(path):
    """A T-shaped block in millimetres (80×20 bar on a 30×40 stem, 40 deep): not convex."""
    outline = np.array([[-15, -30], [15, -30], [15, 10], [40, 10], [40, 30], [-40, 30], [-40, 10], [-15, 10]], float)
    # a fan from the stem's inner corners covers the T: stem quad, then the bar quad
    tris = np.array([[0, 1, 2], [0, 2, 7], [7, 2, 3], [7, 3, 4], [7, 4, 5], [7, 5, 6]])
    mesh = trimesh.creation.extrude_triangulation(outline, tris, 40.0)
    assert mesh.is_watertight and not mesh.is_convex
    mesh.export(path)
    return path


def test_oracle_picks_parts_loaded_from_an_unseen_stl(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    stl = _t_block_mm(tmp_path / "t_block.stl")
    cell = SimCell(SimCellConfig(parts=(str(stl),), n_parts=5, seed=0))
    geo = next(iter(cell.part_types.values()))
    assert len(geo.collision_hulls) >= 2  # decomposed: the T is not convex
    assert 0.079 < geo.extent_m().max() < 0.081  # millimetres detected
    vis, _ = cell.visibility("overhead")
    assert sum(v.visible_px > 0 for v in vis.values()) >= 3
    report = run_oracle(cell, cell, OracleConfig())
    assert report.picked >= 3
    assert report.success_rate >= 0.6
    assert cell.safety_counters()["workspace_violations"] == 0
