"""Onboarding cache keys and the recipe registry."""

import dataclasses

import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.errors import UnknownNameError
from binpick.recipes.onboarding import OnboardingConfig, model_key, onboarding_key, photos_key
from binpick.recipes.registry import get_recipe


def test_same_inputs_same_key_and_any_change_retrains():
    cell, cfg = SimCellConfig(parts=("cuboid",)), OnboardingConfig()
    assert onboarding_key(cell, cfg) == onboarding_key(SimCellConfig(parts=("cuboid",)), OnboardingConfig())
    assert onboarding_key(cell, cfg) != onboarding_key(SimCellConfig(parts=("bracket",)), cfg)
    more_epochs = dataclasses.replace(cfg, locator=dataclasses.replace(cfg.locator, epochs=cfg.locator.epochs + 1))
    assert onboarding_key(cell, cfg) != onboarding_key(cell, more_epochs)
    # a training change keeps the photos; a photo change keeps nothing
    assert photos_key(cell, cfg) == photos_key(cell, more_epochs)
    assert photos_key(cell, cfg) != photos_key(cell, dataclasses.replace(cfg, board_views=cfg.board_views + 1))
    assert model_key("segmenter", cfg, "D") == model_key("segmenter", more_epochs, "D")
    assert model_key("locator", cfg, "A") != model_key("locator", cfg, "D")


def test_a_mesh_part_is_keyed_by_its_content(tmp_path):
    a, b = tmp_path / "a.stl", tmp_path / "b.stl"
    a.write_bytes(b"solid x\nendsolid x\n")
    b.write_bytes(b"solid x\nendsolid x\n")
    cfg = OnboardingConfig()
    assert photos_key(SimCellConfig(parts=(str(a),)), cfg) == photos_key(SimCellConfig(parts=(str(b),)), cfg)
    b.write_bytes(b"solid y\nendsolid y\n")
    assert photos_key(SimCellConfig(parts=(str(a),)), cfg) != photos_key(SimCellConfig(parts=(str(b),)), cfg)


def test_unknown_recipe_lists_the_choices():
    with pytest.raises(UnknownNameError, match="valid recipes: .*two-level.*unet-watershed"):
        get_recipe("nope")
