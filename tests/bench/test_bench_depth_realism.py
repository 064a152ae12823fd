"""``binpick bench depth``: the depth measures on synthetic images, and the command on one cell frame
(with the shared real frames where they are)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from binpick.bench.depth_measures import (
    depth_measures,
    edge_band,
    edge_pixels,
    floor_region,
    flying_pixel_share,
    hole_fraction,
)

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def _step(near_m: float = 0.9, far_m: float = 1.0) -> np.ndarray:
    d = np.full((60, 120), far_m, np.float32)
    d[:, 60:] = near_m
    return d


def test_hole_fractions_in_a_region():
    d = np.ones((10, 10), np.float32)
    d[:2] = 0.0
    assert hole_fraction(d) == pytest.approx(0.2)
    region = np.zeros((10, 10), bool)
    region[:5] = True
    assert hole_fraction(d, region) == pytest.approx(0.4)
    assert np.isnan(hole_fraction(d, np.zeros((10, 10), bool)))


def test_edge_band_spans_holes_and_ignores_gentle_slopes():
    d = _step()
    d[:, 55:60] = 0.0  # a shadow against the step
    band = edge_band(d, 0.02, 4)
    assert band[:, 55:60].all() and not band[:, :50].any() and not band[:, 66:].any()  # the hole, ±4 px of its middle
    slope = np.tile(np.linspace(1.0, 1.05, 120, dtype=np.float32), (60, 1))  # 0.4 mm per pixel
    assert not edge_band(slope, 0.02, 4).any()
    m = depth_measures(d)
    assert m["hole_fraction_near_edges"] > 0.3 and m["hole_fraction_flat"] == 0.0


def test_flying_pixels_are_between_the_sides():
    d = _step()
    assert edge_pixels(d).sum() == 2 * 60 and flying_pixel_share(d) == 0.0
    d[::2, 59] = 0.95  # every other row's edge pixel halfway
    share = flying_pixel_share(d, 0.02, 0.008)
    assert 0.1 < share < 0.5


def test_floor_region_of_a_bin():
    fx = 500.0
    d = np.full((120, 160), 1.0, np.float32)  # floor 1 m away
    d[:10], d[-10:], d[:, :10], d[:, -10:] = 0.8, 0.8, 0.8, 0.8  # walls' rims nearer
    d[50:60, 70:80] = 0.0  # a hole in the floor belongs to it
    region = floor_region(d, fx, fx, 79.5, 59.5)
    assert region[10:110, 10:150].all() and not region[:10].any() and not region[:, -10:].any()


def test_bench_depth_writes_its_json(tmp_path):
    from typer.testing import CliRunner

    from binpick.cli.main import app

    out = tmp_path / "depth.json"
    r = CliRunner().invoke(app, ["bench", "depth", "--json", str(out), "--frames", "1",
                                 "--real-dir", str(REAL if REAL.is_dir() else tmp_path / "none")])
    assert r.exit_code == 0, r.output
    res = json.loads(out.read_text())
    cell = {k: v for k, v in res["frames"].items() if v["set"] == "cell"}
    assert set(cell) == {"cell/empty", "cell/seed0"}
    m = cell["cell/seed0"]
    assert 0 < m["hole_fraction_region"] < 0.5 and m["hole_fraction_near_edges"] > m["hole_fraction_flat"]
    assert 0.3 < m["region_share"] < 0.9  # the bin's floor, not the table around it
    assert set(res["cell_within_real_range"]) >= set(res["compared"])
    real = [v for v in res["frames"].values() if v["set"] == "arc-bins" and v["kind"] == "objects"]
    if (REAL / "arc-bins").is_dir():
        assert len(real) == 3 and all(0.2 < v["hole_fraction"] < 0.4 for v in real)  # the README's 24–37 %
        lo, hi = res["real_range"]["hole_fraction_region"]
        assert 0 < lo <= hi < 0.5
        assert all(res["cell_within_real_range"][k] for k in res["compared"])  # the defaults are matched
    else:
        assert real == [] and res["real_range"]["hole_fraction_region"] is None
        assert res["cell_within_real_range"]["hole_fraction_region"] is None
