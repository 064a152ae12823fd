"""Onboarding cache keys: the cell's description, the parts and the configuration; the recipe registry."""

import dataclasses

import pytest

from binpick.cell.sim.config import SimCellConfig, ToolGeometry
from binpick.errors import UnknownNameError
from binpick.pipeline.cache import step_dir
from binpick.recipes.registry import get_recipe
from binpick.recipes.two_level_models import OnboardingConfig, _model_key, _session_key
from binpick.wiring.sim import sim_workcell


@pytest.fixture(scope="module")
def work():
    return sim_workcell(SimCellConfig(parts=("cuboid",), n_parts=0))


def test_same_inputs_same_key_and_any_change_retrains(work):
    cfg = OnboardingConfig()
    parts = ("cuboid",)
    key = _session_key(work, cfg, parts)
    assert step_dir("two-level", "session", key) == step_dir("two-level", "session", _session_key(work, cfg, parts))
    assert key != _session_key(work, cfg, ("bracket",))
    assert key != _session_key(work, dataclasses.replace(cfg, board_views=cfg.board_views + 1), parts)
    more_epochs = dataclasses.replace(cfg, locator=dataclasses.replace(cfg.locator, epochs=cfg.locator.epochs + 1))
    assert key == _session_key(work, more_epochs, parts)  # a training change keeps the photos
    assert _model_key("locator", cfg, "D") != _model_key("locator", more_epochs, "D")
    assert _model_key("segmenter", cfg, "D") == _model_key("segmenter", more_epochs, "D")
    assert _model_key("locator", cfg, "A") != _model_key("locator", cfg, "D")


def test_the_key_follows_the_cell_description_not_the_episode(work):
    cfg, parts = OnboardingConfig(), ("cuboid",)
    other_episode = sim_workcell(SimCellConfig(parts=("cuboid",), n_parts=5, seed=9, light="weak"))
    assert _session_key(work, cfg, parts) == _session_key(other_episode, cfg, parts)
    other_cup = sim_workcell(SimCellConfig(parts=("cuboid",), n_parts=0, tool=ToolGeometry(cup_radius_m=0.01)))
    assert _session_key(work, cfg, parts) != _session_key(other_cup, cfg, parts)


def test_a_mesh_part_is_keyed_by_its_content(tmp_path, work):
    a, b = tmp_path / "a.stl", tmp_path / "b.stl"
    a.write_bytes(b"solid x\nendsolid x\n")
    b.write_bytes(b"solid x\nendsolid x\n")
    cfg = OnboardingConfig()
    assert _session_key(work, cfg, (str(a),)) == _session_key(work, cfg, (str(b),))
    b.write_bytes(b"solid y\nendsolid y\n")
    assert _session_key(work, cfg, (str(a),)) != _session_key(work, cfg, (str(b),))


def test_unknown_recipe_lists_the_choices():
    with pytest.raises(UnknownNameError, match="valid recipes: .*two-level.*unet-watershed"):
        get_recipe("nope")
