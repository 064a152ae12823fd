"""The simulated cell wired for onboarding and runs: the cell, its stager, its labels, its photographer."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig
from binpick.cell.sim.stager import SimLabels, SimStager
from binpick.collect.workcell import PhotoRequest, Workcell

__all__ = ["sim_workcell", "SimPhotographer"]


class SimPhotographer:
    """Shoots a :class:`PhotoRequest` in the simulated cell (:mod:`binpick.cell.sim.photo_session`)."""

    def __init__(self, cell_cfg: SimCellConfig) -> None:
        self.cell_cfg = cell_cfg

    def __call__(self, out_dir: Path, request: PhotoRequest, progress: Callable[[str], None]) -> None:
        from binpick.cell.sim.photo_session import PhotoSessionConfig, shoot_photos

        session = PhotoSessionConfig(lights=request.lights, parts=request.parts, board_views=request.board_views,
                                     seed=request.seed, backgrounds=request.backgrounds,
                                     part_poses=request.part_poses, wrist_positions=request.wrist_positions)
        shoot_photos(out_dir, session, dataclasses.replace(self.cell_cfg, contamination=False), progress=progress)


def sim_workcell(cfg: SimCellConfig, clean: bool = True) -> Workcell:
    """A simulated cell of ``cfg`` with its stager, labels and photographer; ``clean`` turns the injected
    faults off (onboarding collects data in a healthy cell)."""
    if clean:
        cfg = dataclasses.replace(cfg, faults=FaultConfig())
    cell = SimCell(cfg)
    return Workcell(cell, SimStager(cell), SimLabels(cell), SimPhotographer(cfg))
