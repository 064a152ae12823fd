"""Recipe binpick in the cell: zero training empties a bin; learned mode names the instances with a U-Net
taught from the parts' meshes rendered in the cell, and sorts them into the tray's slots."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from binpick.bench.recipe_picks import flat_record
from binpick.bench.scorers import scorers_for
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.pipeline.loop import run_pipeline
from binpick.recipes.registry import get_recipe
from binpick.stages.class_vote import ClassVote
from binpick.stages.suction import sort_place_xy
from binpick.wiring.sim import sim_workcell

PARTS = ("cube", "octagonal_prism")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _run(cfg, models, cell):
    entry = get_recipe("binpick")
    places = []  # the tool's targets over the tray at the release height, in order
    move, tray = cell.move_tool, cell.describe().tray

    def over_tray(T) -> bool:
        lo, hi = tray.lo_xy_m, tray.hi_xy_m
        return abs(T[2, 3] - cfg.pick.place_z_m) < 1e-9 and bool(np.all((T[:2, 3] > lo) & (T[:2, 3] < hi)))

    cell.move_tool = lambda T, *a, **k: (places.append(tuple(T[:2, 3])) if over_tray(T) else None,
                                         move(T, *a, **k))[1]
    run = run_pipeline(cell, entry.build(cell, models, cfg), scorers_for("binpick", cell, models, cfg))
    return run, places


def test_zero_training_empties_a_small_bin_with_no_model(cache):
    entry = get_recipe("binpick")
    cfg = entry.config()
    models = entry.onboard(sim_workcell(SimCellConfig(parts=PARTS)), cfg, PARTS, lambda _m: None)
    assert models.unet is None and models.empty_reference is not None
    cell = SimCell(SimCellConfig(parts=PARTS, n_parts=4, seed=5))
    run, places = _run(cfg, models, cell)
    assert run.picked == 4 and run.stop_reason == "bin_empty", run.failure_reasons()
    assert all(r.candidate.get("class_name") is None for r in run.records)
    np.testing.assert_allclose(places, [cfg.pick.place_xy_m] * 4, atol=1e-9)


def test_learned_mode_sorts_by_the_class_its_u_net_names(cache):
    entry = get_recipe("binpick")
    cfg = entry.config(["mode=learned", "learned.capture.n_images=4", "learned.capture.n_parts=4,6",
                        "learned.train.epochs=6", "learned.train.input_size=64,48"])
    models = entry.onboard(sim_workcell(SimCellConfig(parts=PARTS)), cfg, PARTS, lambda _m: None)
    assert models.unet is not None and set(models.unet.class_names) == set(PARTS)
    cell = SimCell(SimCellConfig(parts=PARTS, n_parts=4, seed=5))
    pipe = entry.build(cell, models, cfg)
    assert isinstance(pipe.sense.perceive_stage, ClassVote)
    cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, max_attempts=4))
    run, places = _run(cfg, models, cell)
    delivered = [flat_record(r) for r in run.records if r.success]
    assert delivered, run.failure_reasons()
    slots = {name: sort_place_xy(cfg.pick.place_xy_m, k, len(models.unet.class_names), cfg.sort_spacing_m)
             for k, name in enumerate(models.unet.class_names, 1)}
    for r, place in zip(delivered, places):  # each part released over the slot of the class it was named
        expected = slots.get(r["class_name"], tuple(cfg.pick.place_xy_m))
        assert place == pytest.approx(expected, abs=1e-9)
        assert "class_correct" in r  # scored against the truth after the fact


def test_jaw_mode_grasps_parts_with_no_model(cache):
    from binpick.recipes.registry import JAW_PARTS
    from binpick.wiring.sim import recipe_cell_config

    entry = get_recipe("binpick-jaw")
    assert entry.needs.tool_kind == "jaw" and entry.default_parts == JAW_PARTS
    cfg = entry.config()
    cell_cfg = recipe_cell_config(SimCellConfig(parts=JAW_PARTS, n_parts=3, seed=2), "jaw", None)
    models = entry.onboard(sim_workcell(cell_cfg), cfg, JAW_PARTS, lambda _m: None)
    cell = SimCell(cell_cfg)
    cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, max_attempts=4))
    run = run_pipeline(cell, entry.build(cell, models, cfg), [])
    assert run.picked >= 2, run.failure_reasons()
    tried = [r for r in run.records if r.executed]
    assert all(r.candidate["tool_kind"] == "jaw" for r in tried)
    with pytest.raises(Exception, match="tool.kind=jaw"):
        suction = SimCell(SimCellConfig(parts=PARTS, n_parts=1))
        entry.build(suction, models, cfg)
