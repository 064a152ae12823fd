"""Ground-truth values a simulated cell can report (no simulator types).

Policies that are allowed to cheat (the oracle) and benchmarks that score
recipes read these; recipes themselves must not.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class PartState:
    """One part instance. ``status`` is 'in_bin', 'in_tray' or 'lost' (fell elsewhere)."""

    id: int
    name: str
    T_world_part: np.ndarray
    status: str


@dataclass(frozen=True)
class Visibility:
    """How one part appears in one camera."""

    part_id: int
    visible_px: int
    unoccluded_px: int  # pixels it would cover if nothing else were in front of it
    occluded_by: tuple[int, ...]  # parts seen in front of it (for the overhead camera: on top of it)

    @property
    def visible_fraction(self) -> float:
        return self.visible_px / self.unoccluded_px if self.unoccluded_px else 0.0


@dataclass(frozen=True)
class GraspCandidate:
    """A flat suction site on a part, in the world frame."""

    part_id: int
    point_world: np.ndarray  # (3,) metres, on the part surface
    normal_world: np.ndarray  # (3,) unit, out of the surface
    clear: bool  # nothing above it over the cup's footprint and the surface is flat there
    obstruction: str = ""  # why not clear: "covered" (another part above), "not_flat" (edge, step, hole)

    @property
    def tilt_rad(self) -> float:
        return float(np.arccos(np.clip(self.normal_world[2], -1.0, 1.0)))


@runtime_checkable
class GroundTruthSource(Protocol):
    def part_states(self) -> tuple[PartState, ...]: ...

    def grasp_candidates(self) -> tuple[GraspCandidate, ...]: ...

    def part_surface_points(self, part_id: int) -> np.ndarray:
        """(N,3) points on the part's surface (its mesh vertices), world frame."""
        ...

    def covered_fractions(self) -> dict[int, float]:
        """Per part in the bin, the fraction of it hidden under other parts, seen from above."""
        ...

    def held_part(self) -> int | None:
        """Id of the part the cup holds right now, if any."""
        ...

    def safety_counters(self) -> dict[str, int]:
        """``workspace_violations`` (measured excursions) and ``refused_moves``."""
        ...

    def render_truth(self, camera: str) -> dict[str, np.ndarray]:
        """Noise-free ``rgb``, ``depth_m`` and ``instances`` (part id per pixel, 0 = none) of one camera."""
        ...
