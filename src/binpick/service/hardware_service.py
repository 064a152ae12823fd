"""The vision service over a hardware cell (``cell.yaml`` with hardware drivers): the recipe onboarded on
the real cell itself (no stager, no simulator), the cell behind one thread as the twin's is."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from binpick.cell.cell_file import load_cell_file
from binpick.cell.one_thread import OneThread
from binpick.collect.workcell import Workcell
from binpick.recipes.registry import get_recipe
from binpick.service.sim_twin import Recording, served_recipe
from binpick.service.vision import ServiceConfig, VisionService
from binpick.wiring.hardware import hardware_cell

__all__ = ["hardware_service"]


def hardware_service(recipe: str, cell_file: str | Path, recipe_overrides: list[str] | None = None,
                     dry_run: bool = False, cfg: ServiceConfig = ServiceConfig(),
                     recording: Recording = Recording(), say: Callable[[str], None] = lambda _m: None):
    """``(VisionService, cell)`` for ``recipe`` on the hardware cell of ``cell_file``.

    Onboarding runs on the cell: the zero-training ``binpick`` recipe captures its empty-bin reference the
    first time (the bin must be empty then) and is cached per cell description; recipes that train need a
    stager and say so. ``dry_run`` drives a UR through the recording dry run.
    """
    cf = load_cell_file(cell_file)
    entry = get_recipe(recipe)
    recipe_cfg = entry.config(recipe_overrides)
    cell, hw = OneThread.made(lambda: hardware_cell(cf, dry_run=dry_run))
    try:
        models = entry.onboard(Workcell(cell), recipe_cfg, cf.parts or tuple(entry.default_parts), say)
        return served_recipe(recipe, cell, models, recipe_cfg, cfg, recording), cell
    except BaseException:
        cell._run(hw.close)
        cell.close()
        raise
