"""The narrow protocol through which data collection stages a scene: the simulator implements it.

A stager puts parts where a capture needs them, snapshots and restores the
scene (to try several grasps on the same bin), sets the light and restarts the
sensor noise (so a shot depends only on its own seed and a resumed capture run
writes the same bytes). A real robot cannot do most of this, so a real cell has
no stager: only the collections that work through the :class:`~binpick.cell.interface.Cell`
alone run there.

Frames and units: base frame, metres; poses ``(4, 4)`` homogeneous transforms.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Stager"]


@runtime_checkable
class Stager(Protocol):
    """Stages the scene of one cell (the same cell object stays valid across :meth:`new_bin`)."""

    @property
    def light_presets(self) -> tuple[str, ...]:
        """The light names :meth:`set_light` takes."""
        ...

    @property
    def board_size_m(self) -> tuple[float, float]:
        """``(x, y)`` outline of the calibration board's white backing plate that :meth:`show_board` holds,
        metres (the rectangle of the colour-depth calibration)."""
        ...

    def identity(self) -> dict[str, object]:
        """Plain, JSON-able data of what the staged scenes are built from, as the stager was made (the
        simulator: its cell config: part types, cameras, bin, tool, physics); :meth:`new_bin`'s arguments
        do not change it. Collected data records it and fingerprints its folder with it, so that a resumed
        capture of another cell is refused."""
        ...

    def new_bin(self, seed: int, n_parts: int | None = None, light: str | None = None) -> None:
        """Replace the scene with a freshly dropped, settled bin of ``n_parts`` parts under ``light`` (one of
        :attr:`light_presets`; None for either: as before), everything random drawn from ``seed``."""
        ...

    def part_ids(self) -> tuple[int, ...]:
        """The ids of the parts in the scene now."""
        ...

    def place_part(self, part_id: int, T_base_part: np.ndarray) -> None:
        """Put a part at ``T_base_part`` exactly, without letting physics act on it until the next motion."""
        ...

    def drop_part(self, part_id: int, xy_m: tuple[float, float], yaw_rad: float = 0.0) -> None:
        """Lay a part on the bin floor at ``xy_m``, upright and turned by ``yaw_rad``, and let it settle."""
        ...

    def remove_part(self, part_id: int) -> None:
        """Take a part out of the scene (out of sight, no collisions)."""
        ...

    def pose_tool(self, T_base_tool: np.ndarray) -> bool:
        """Set the arm so the tool is at ``T_base_tool`` without a simulated move; False (nothing changed)
        when no collision-free arm configuration reaches it."""
        ...

    def save_scene(self) -> object:
        """An opaque snapshot of the whole scene (parts, arm, time) for :meth:`restore_scene`."""
        ...

    def restore_scene(self, state: object) -> None:
        """Put the scene back to a snapshot exactly (suction off, jaws open)."""
        ...

    def set_light(self, preset: str, seed: int | Sequence[int]) -> None:
        """Light the scene with ``preset`` (one of :attr:`light_presets`), its random parts drawn from ``seed``
        (an int or a sequence of ints: the entropy of a :class:`numpy.random.SeedSequence`)."""
        ...

    def reseed_noise(self, seed: int) -> None:
        """Restart the sensors' noise at ``seed``."""
        ...

    def show_board(self, T_base_board: np.ndarray | None) -> None:
        """Hold the calibration board (its white backing plate) at a pose; None puts it away."""
        ...
