"""The simulated cell wired for onboarding and runs: the cell, its stager, its labels, its photographer."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig, ToolGeometry
from binpick.cell.sim.stager import SimLabels, SimStager
from binpick.collect.grasp_config import CAMERA as GRASP_CAMERA
from binpick.collect.pose_config import DEFAULT_PART
from binpick.collect.workcell import PhotoRequest, Workcell

__all__ = ["sim_workcell", "SimPhotographer", "JAW_PARTS", "KINECT_DEPTH_PX", "jaw_cell_config", "pose_cell_config"]

JAW_PARTS: tuple[str, ...] = ("shaver_handle", "tin_can", "soap_bar")
"""The cell's parts for the parallel-jaw gripper (seed 003): long and thin, round, boxy."""

KINECT_DEPTH_PX = (320, 240)
"""The overhead camera's depth sensor in the jaw cell: half the colour resolution each way (the paper's
Kinect: 512 × 424 depth under 1920 × 1080 colour)."""


class SimPhotographer:
    """Shoots a :class:`PhotoRequest` in the simulated cell (:func:`binpick.cell.sim.photo_session.shoot_photos`)."""

    def __init__(self, cell_cfg: SimCellConfig) -> None:
        self.cell_cfg = cell_cfg

    def __call__(self, out_dir: Path, request: PhotoRequest, progress: Callable[[str], None]) -> None:
        from binpick.cell.sim.photo_config import PhotoSessionConfig
        from binpick.cell.sim.photo_session import shoot_photos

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


def jaw_cell_config(base: SimCellConfig | None = None, parts: tuple[str, ...] = JAW_PARTS,
                    depth_size_px: tuple[int, int] | None = KINECT_DEPTH_PX) -> SimCellConfig:
    """``base`` (default cell) with the parallel-jaw tool, ``parts``, and (unless None, or ``base``
    sets one) a separate overhead depth sensor of ``depth_size_px``, as the paper's Kinect (seed 003)."""
    base = base or SimCellConfig()
    tool = base.tool if base.tool.kind == "jaw" else dataclasses.replace(base.tool, kind="jaw")
    cameras = tuple(dataclasses.replace(c, depth_size_px=depth_size_px)
                    if c.name == GRASP_CAMERA and c.depth_size_px is None and depth_size_px else c
                    for c in base.cameras)
    return dataclasses.replace(base, tool=ToolGeometry(**dataclasses.asdict(tool)), parts=tuple(parts),
                               cameras=cameras)


def pose_cell_config(base: SimCellConfig | None = None, part: str = DEFAULT_PART, n_parts: int = 1) -> SimCellConfig:
    """The cell of seed 001's captures: ``base`` (default config) with ``parts = (part,)`` and ``n_parts``
    (the pose captures' manifests record ``1 + neighbours[1]``, the scan captures' their ``n_parts[0]``)."""
    return dataclasses.replace(base or SimCellConfig(), parts=(part,), n_parts=n_parts)


def recipe_cell_config(base: SimCellConfig, tool_kind: str, overhead_depth_px: tuple[int, int] | None) -> SimCellConfig:
    """``base`` with what a recipe needs of the cell (its tool; a separate overhead depth sensor)."""
    if tool_kind == "jaw":
        return jaw_cell_config(base, base.parts, overhead_depth_px)
    return base
