"""The digital twin: a recipe's vision service over the simulated cell (onboarded from the cache), with the
cell seen only through the :class:`~binpick.cell.interface.Cell` protocol, as a real cell would be."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from binpick.cell.one_thread import OneThread
from binpick.cell.protocol_only import ProtocolOnly
from binpick.recipes.registry import get_recipe
from binpick.service.cycle_db import CycleDB
from binpick.service.from_recipe import service_parts
from binpick.service.snapshots import SnapshotStore
from binpick.service.vision import ServiceConfig, VisionService

__all__ = ["Recording", "served_recipe", "onboarded", "sim_service", "replay_perception"]


@dataclass(frozen=True)
class Recording:
    """Where the service records its cycles (None: not recorded) and how many snapshots it keeps."""

    run_dir: Path | None = None
    snapshots: bool = True
    keep: int = 200

    def open(self) -> tuple[CycleDB | None, SnapshotStore | None]:
        if self.run_dir is None:
            return None, None
        db = CycleDB(self.run_dir / "cycles.sqlite")
        snaps = SnapshotStore(self.run_dir / "snapshots", self.keep) if self.snapshots else None
        return db, snaps


def served_recipe(recipe: str, cell, models, recipe_cfg, cfg: ServiceConfig, recording: Recording) -> VisionService:
    """The vision service of an onboarded recipe on ``cell`` (any :class:`~binpick.cell.interface.Cell`)."""
    entry = get_recipe(recipe)
    pipeline = entry.build(cell, models, recipe_cfg)
    perceive, empty, cfg = service_parts(pipeline, cfg)
    db, snaps = recording.open()
    return VisionService(recipe, perceive, cell, cell.describe(), empty, cfg, db, snaps,
                         str(getattr(models, "root", "") or ""))


def onboarded(recipe: str, cell_cfg, recipe_overrides: list[str] | None, say: Callable[[str], None]):
    """``(cell config with the recipe's tool, recipe config, models)``: the recipe onboarded on the simulated
    cell of ``cell_cfg`` (from the cache when it was before)."""
    from binpick.wiring.sim import recipe_cell_config, sim_workcell

    entry = get_recipe(recipe)
    cell_cfg = recipe_cell_config(cell_cfg, entry.needs.tool_kind, entry.needs.overhead_depth_px)
    recipe_cfg = entry.config(recipe_overrides)
    return cell_cfg, recipe_cfg, entry.onboard(sim_workcell(cell_cfg), recipe_cfg, cell_cfg.parts, say)


def sim_service(recipe: str, cell_cfg, recipe_overrides: list[str] | None = None,
                cfg: ServiceConfig = ServiceConfig(), recording: Recording = Recording(),
                say: Callable[[str], None] = lambda _m: None):
    """``(VisionService, cell, sim cell)`` for ``recipe`` over a fresh simulated cell of ``cell_cfg`` (a
    :class:`~binpick.cell.sim.config.SimCellConfig` already carrying its camera models); onboards from the
    cache. The returned cell is the protocol-only view the service and the twin use."""
    from binpick.cell.sim.cell import SimCell

    cell_cfg, recipe_cfg, models = onboarded(recipe, cell_cfg, recipe_overrides, say)
    made: dict[str, SimCell] = {}

    def make() -> ProtocolOnly:  # on the cell's own thread: the renderer's context is bound to it
        made["sim"] = SimCell(dataclasses.replace(cell_cfg))
        return ProtocolOnly(made["sim"])

    cell, _view = OneThread.made(make)
    sim = made["sim"]
    return served_recipe(recipe, cell, models, recipe_cfg, cfg, recording), cell, sim


def replay_perception(recipe: str, cell_cfg, recipe_overrides: list[str] | None,
                      say: Callable[[str], None] = lambda _m: None) -> Callable:
    """``(description, folders) → Perceive``: the served recipe's perception, with the models onboarded for
    ``cell_cfg``, on the recorded frames as a camera (:class:`~binpick.cell.folder_cell.FolderCell`)."""
    from binpick.cell.folder_cell import FolderCell

    _cfg, recipe_cfg, models = onboarded(recipe, cell_cfg, recipe_overrides, say)
    entry = get_recipe(recipe)

    def perceive_for(description, folders):
        pipeline = entry.build(FolderCell(folders, description), models, recipe_cfg)
        return service_parts(pipeline, ServiceConfig())[0]

    return perceive_for
