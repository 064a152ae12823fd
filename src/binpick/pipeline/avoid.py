"""The pick loop's memory of spots that failed: not tried again for a few cycles, within a radius."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from binpick.errors import ConfigError

__all__ = ["AvoidConfig", "AvoidedSpot", "AvoidList"]


@dataclass(frozen=True)
class AvoidConfig:
    """How failed spots are remembered (lengths in metres).

    Attributes:
        radius_m: a candidate this close (in xy) to a remembered spot is at that spot.
        cycles: a spot is remembered for this many cycles after it failed.
        policy: ``"drop"``: candidates at remembered spots are not tried; ``"last"``: they are tried after
            every other candidate of the cycle; ``"keep"``: the loop tries them in perception's order
            (the perception stage reads the list itself, e.g. to mask the spots out of its image).
        reasons: only failures whose reason kind (the text before ``:``) is one of these are remembered;
            empty: every failure and every rejection.
        max_spots: at most this many spots are remembered (the oldest are forgotten first).
    """

    radius_m: float = 0.03
    cycles: int = 3
    policy: Literal["drop", "last", "keep"] = "drop"
    reasons: tuple[str, ...] = ()
    max_spots: int = 32

    def __post_init__(self) -> None:
        if self.radius_m < 0 or self.cycles < 0 or self.max_spots < 1:
            raise ConfigError(f"avoid: radius_m and cycles must be >= 0 and max_spots >= 1, got {self.radius_m}, "
                              f"{self.cycles}, {self.max_spots}")
        if self.policy not in ("drop", "last", "keep"):
            raise ConfigError(f"avoid.policy {self.policy!r} is not one of drop, last, keep")


@dataclass(frozen=True, eq=False)
class AvoidedSpot:
    """A remembered failure: where (``(3,)`` base frame, metres), why, and for how many more cycles."""

    point_base_m: np.ndarray
    reason: str
    cycles_left: int


class AvoidList:
    """Spots that failed recently. The loop owns it: it adds failures, ages it once per cycle, and orders
    candidates by it; perception and refinement stages may read it."""

    def __init__(self, cfg: AvoidConfig) -> None:
        self.cfg = cfg
        self._spots: list[AvoidedSpot] = []

    @property
    def spots(self) -> tuple[AvoidedSpot, ...]:
        return tuple(self._spots)

    def remembers(self, reason: str) -> bool:
        """Whether a failure with this reason is remembered."""
        return not self.cfg.reasons or reason.split(":", 1)[0].strip() in self.cfg.reasons

    def add(self, point_base_m: np.ndarray, reason: str) -> None:
        """Remember a failed spot (if its reason kind is one the config remembers)."""
        if self.cfg.cycles == 0 or not self.remembers(reason):
            return
        self._spots.append(AvoidedSpot(np.asarray(point_base_m, float).reshape(3).copy(), reason, self.cfg.cycles))
        del self._spots[:-self.cfg.max_spots]

    def age(self) -> None:
        """One cycle has passed: forget spots whose time is up."""
        self._spots = [AvoidedSpot(s.point_base_m, s.reason, s.cycles_left - 1) for s in self._spots
                       if s.cycles_left > 1]

    def clear(self) -> None:
        self._spots = []

    def near(self, point_base_m: np.ndarray, radius_m: float | None = None) -> bool:
        """Whether ``point_base_m`` lies within ``radius_m`` (default: the config's) of a remembered spot, in xy."""
        r = self.cfg.radius_m if radius_m is None else radius_m
        p = np.asarray(point_base_m, float).reshape(-1)[:2]
        return any(float(np.linalg.norm(s.point_base_m[:2] - p)) < r for s in self._spots)
