"""Recipe names → how to run them in the cell (one entry per published system, plus ours later)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from binpick.errors import UnknownNameError

__all__ = ["RECIPES", "get_recipe", "RecipeEntry"]


@dataclass(frozen=True)
class RecipeEntry:
    name: str
    seed_paper: str
    summary: str
    make_policy: Callable  # (cell config, overrides, say) → Policy for binpick.control.pick_run.run_episodes


def _two_level(cell_cfg, overrides, say):
    from binpick.config_override import apply_overrides
    from binpick.recipes.onboarding import onboard
    from binpick.recipes.two_level import TwoLevelRecipeConfig, run_two_level

    cfg = apply_overrides(TwoLevelRecipeConfig(), list(overrides or []))
    models = onboard(cell_cfg, cfg.onboarding, say)
    return (lambda cell, on_attempt: run_two_level(cell, cell, models, cfg, on_attempt)), cfg, models


RECIPES: dict[str, RecipeEntry] = {
    "two-level": RecipeEntry("two-level", "000", "CFN locator on the overhead image, U-Net on the wrist pair, "
                             "stereo servo, suction", _two_level),
}


def get_recipe(name: str) -> RecipeEntry:
    if name not in RECIPES:
        raise UnknownNameError("recipe", name, RECIPES)
    return RECIPES[name]
