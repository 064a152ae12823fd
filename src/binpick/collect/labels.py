"""Where the labels of collected data come from: the simulator's own knowledge of its scene.

A simulated cell answers these from its ground truth; data collected on a real
cell is labelled by the gripper's sensor (grasp attempts) or by annotations a
user imports (``binpick bins import``). Only data collection reads labels: a
recipe's run never does.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["LabelSource"]


@runtime_checkable
class LabelSource(Protocol):
    """Labels of the scene in front of one cell's cameras."""

    def part_states(self) -> tuple:
        """Every part: objects with ``id``, ``name``, ``T_world_part`` ``(4, 4)`` and ``status``
        (``"in_bin"``, ``"in_tray"``, ``"lost"``, ``"pending"``)."""
        ...

    def part_types(self) -> tuple[str, ...]:
        """The names (``PartState.name``) of the part types scenes are made of, in the configured order:
        the object classes of labelled data (class ``k + 1`` is the ``k``-th), whichever appear in a scene."""
        ...

    def part_vertices(self, part_id: int) -> np.ndarray:
        """``(N, 3)`` the part's mesh vertices in its own frame, metres."""
        ...

    def instances(self, camera: str, hide_robot: bool = False) -> np.ndarray:
        """``(H, W)`` int: the id of the part seen at each colour pixel of ``camera`` (0: none); with
        ``hide_robot``, as if the arm were not there."""
        ...

    def visibility(self, camera: str) -> dict:
        """Per part in the bin, how ``camera`` sees it: objects with ``visible_px``, ``unoccluded_px``,
        ``occluded_by`` (ids of parts in front of it) and ``visible_fraction``."""
        ...

    def render_truth(self, camera: str) -> dict[str, np.ndarray]:
        """Noise-free ``rgb``, ``depth_m`` and ``instances`` of ``camera``, lined up with its colour image."""
        ...
