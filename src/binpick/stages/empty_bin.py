"""The empty-bin check the pick loop asks when a cycle found nothing to pick."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from binpick.cell.description import BinRegion
from binpick.perception.empty_bin import (
    EmptyBinConfig,
    EmptyReference,
    compare_with_reference,
)
from binpick.pipeline.stages import StageContext

__all__ = ["EmptyBinCheck"]


@dataclass(frozen=True, eq=False)
class EmptyBinCheck:
    """Home the arm, capture each camera that has a reference, and compare its depth with the empty bin's.

    The bin is empty when every comparable view matches; a view taken from another pose than its
    reference's (a camera that moved) cannot say, and with no comparable view the bin is not called empty.
    """

    references: Mapping[str, EmptyReference]
    bin: BinRegion
    cfg: EmptyBinConfig = field(default_factory=EmptyBinConfig)
    name: str = "empty_bin"

    def is_empty(self, ctx: StageContext) -> tuple[bool, str]:
        cell = ctx.need_cell(self.name)
        cell.home()
        verdicts, whys = [], []
        for cam, ref in self.references.items():
            frame = cell.capture(cam)
            if frame.depth_m is None:
                whys.append(f"{cam}: no depth in the frame")
                continue
            empty, why = compare_with_reference(frame.depth_m, frame.T_base_camera, ref, self.bin, self.cfg)
            whys.append(why)
            if empty is not None:
                verdicts.append(empty)
        return (bool(verdicts) and all(verdicts)), "; ".join(whys) or "no camera to compare"
