"""What every recipe shares for its stop decision: the cell's empty-bin reference (an onboarding step,
cached per cell) and the loop's empty-bin check on it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from binpick.cell.interface import Cell
from binpick.collect.empty_reference import (
    capture_empty_reference,
    depth_cameras,
    load_empty_reference,
    save_empty_reference,
)
from binpick.collect.workcell import Workcell
from binpick.perception.empty_bin import EmptyBinConfig
from binpick.pipeline.cache import cached_step
from binpick.stages.empty_bin import EmptyBinCheck

__all__ = ["onboard_empty_reference", "empty_check"]

Say = Callable[[str], None]


def onboard_empty_reference(work: Workcell, say: Say = lambda _m: None, root: Path | None = None) -> Path | None:
    """The folder of the empty bin's reference depth images (cached per cell description), or None when the
    cell has no fixed depth camera. With a stager the parts are taken out for the shots; on a real cell the
    bin must be empty the first time this runs. Recipes onboard it first, on the cell as it was made, so
    that it is the same whichever of their other steps were cached (a resumed onboarding ends the same)."""
    if not depth_cameras(work.cell):
        say("the cell has no fixed depth camera: the pick loop will decide that the bin is empty from "
            "perception alone")
        return None

    def build(folder: Path) -> None:
        if work.stager is None:
            say("capturing the empty-bin reference: the bin must be empty now")
        save_empty_reference(folder, capture_empty_reference(work.cell, work.stager))

    return cached_step("cell", "empty-bin", {"cell": work.cell.describe().identity()}, build, say, root,
                       what="empty-bin reference")


def empty_check(cell: Cell, reference: Path | None, cfg: EmptyBinConfig) -> EmptyBinCheck | None:
    """The loop's empty-bin check on an onboarded reference folder (None without one)."""
    return None if reference is None else EmptyBinCheck(load_empty_reference(reference), cell.describe().bin, cfg)
