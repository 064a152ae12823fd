"""The simulated cell's stager and label source: what data collection may ask of the simulator.

:class:`SimStager` implements :class:`binpick.collect.stager.Stager` and
:class:`SimLabels` implements :class:`binpick.collect.labels.LabelSource`, both
structurally (nothing here imports the collection layer), on top of
:mod:`binpick.cell.sim.staging` and the cell's ground truth.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import mujoco
import numpy as np

from binpick.cell.sim import staging
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import LIGHT_PRESETS
from binpick.cell.sim.lights import apply_light_preset
from binpick.cell.truth import PartState, Visibility

__all__ = ["SimStager", "SimLabels"]


class SimStager:
    """Stages scenes of one :class:`SimCell` (the cell object stays the same across new bins)."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell
        self._identity = cell.config.to_dict()  # as built: new_bin's part count and light do not change it

    @property
    def light_presets(self) -> tuple[str, ...]:
        return LIGHT_PRESETS

    @property
    def board_size_m(self) -> tuple[float, float]:
        return self.cell.board_size_m

    def identity(self) -> dict[str, object]:
        """The cell's config as the stager was made (:meth:`SimCellConfig.to_dict`)."""
        return copy.deepcopy(self._identity)

    def new_bin(self, seed: int, n_parts: int | None = None, light: str | None = None) -> None:
        self.cell.reset(int(seed), n_parts, light)

    def part_ids(self) -> tuple[int, ...]:
        return tuple(self.cell.parts_in_bin())

    def place_part(self, part_id: int, T_base_part: np.ndarray) -> None:
        staging.pose_part(self.cell, part_id, T_base_part)

    def drop_part(self, part_id: int, xy_m: tuple[float, float], yaw_rad: float = 0.0) -> None:
        self.cell.place_part(part_id, xy_m, yaw_rad)

    def remove_part(self, part_id: int) -> None:
        staging.park_part(self.cell, part_id)

    def pose_tool(self, T_base_tool: np.ndarray) -> bool:
        return staging.teleport_tool(self.cell, T_base_tool) is not None

    def save_scene(self) -> staging.CellState:
        return staging.save_state(self.cell)

    def restore_scene(self, state: object) -> None:
        if not isinstance(state, staging.CellState):
            raise TypeError(f"restore_scene takes a snapshot from save_scene, got {type(state).__name__}")
        staging.restore_state(self.cell, state)

    def set_light(self, preset: str, seed: int | Sequence[int]) -> None:
        apply_light_preset(self.cell.model, preset, np.random.default_rng(seed))

    def reseed_noise(self, seed: int) -> None:
        staging.reseed_sensor_noise(self.cell, seed)

    def show_board(self, T_base_board: np.ndarray | None) -> None:
        self.cell.show_board(T_base_board)


class SimLabels:
    """Labels of one :class:`SimCell`'s scene, from its ground truth."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell

    def part_states(self) -> tuple[PartState, ...]:
        return self.cell.part_states()

    def part_types(self) -> tuple[str, ...]:
        return tuple(self.cell.part_types)

    def part_vertices(self, part_id: int) -> np.ndarray:
        return self.cell.part_types[self.cell.part_kind[part_id]].visual_vertices

    def instances(self, camera: str, hide_robot: bool = False) -> np.ndarray:
        self.cell._setup(camera)  # an unknown name raises, listing the cameras
        mujoco.mj_forward(self.cell.model, self.cell.data)
        return self.cell.rig.instances(self.cell.data, camera, hide_robot=hide_robot)

    def visibility(self, camera: str) -> dict[int, Visibility]:
        return self.cell.visibility(camera)[0]

    def render_truth(self, camera: str) -> dict[str, np.ndarray]:
        return self.cell.render_truth(camera)
