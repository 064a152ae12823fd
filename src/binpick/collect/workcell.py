"""A cell together with what it offers onboarding: a stager, a label source and a photographer."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from binpick.cell.interface import Cell
from binpick.collect.labels import LabelSource
from binpick.collect.stager import Stager
from binpick.errors import ConfigError

__all__ = ["PhotoRequest", "Photographer", "Workcell"]


@dataclass(frozen=True)
class PhotoRequest:
    """The photos seed 000's onboarding asks a user for (``binpick photos`` writes the same folder).

    Attributes:
        parts: the part specs to photograph, one at a time.
        lights: light presets, one background and one part photo per light.
        backgrounds: empty-bin backgrounds per camera.
        board_views: calibration-board views per camera.
        part_poses: photos of each part (lying flat, then on other faces).
        wrist_positions: wrist-pair backgrounds per light.
        seed: what random choices are drawn from.
    """

    parts: tuple[str, ...]
    lights: tuple[str, ...]
    backgrounds: int
    board_views: int
    part_poses: int
    wrist_positions: int
    seed: int


class Photographer(Protocol):
    """Shoots a :class:`PhotoRequest` into a photo folder (the simulator does; a user does it by hand)."""

    def __call__(self, out_dir: Path, request: PhotoRequest, progress: Callable[[str], None]) -> None: ...


@dataclass(frozen=True, eq=False)
class Workcell:
    """A cell and its optional helpers for data collection.

    Attributes:
        cell: the robot and its cameras.
        stager: puts scenes in front of the cameras; None on a real cell.
        labels: labels of what the cameras see; None on a real cell (labels come from its gripper's
            sensor or from imported annotations).
        photographer: shoots the photos a user would; None on a real cell (the user brings a folder).
    """

    cell: Cell
    stager: Stager | None = None
    labels: LabelSource | None = None
    photographer: Photographer | None = None

    def need_stager(self, what: str) -> Stager:
        """The stager, or a ConfigError saying that ``what`` needs one."""
        if self.stager is None:
            raise ConfigError(f"{what} stages scenes in front of the cameras, which only a simulated cell can do; "
                              "run it in the simulated cell, or bring the data as files")
        return self.stager

    def need_labels(self, what: str) -> LabelSource:
        """The label source, or a ConfigError saying that ``what`` needs one."""
        if self.labels is None:
            raise ConfigError(f"{what} needs labels of what the cameras see, which only a simulated cell gives; "
                              "import annotated images instead")
        return self.labels
