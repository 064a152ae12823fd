"""One pick candidate: what every perception stage produces and every later stage consumes.

Frames and units: base frame, metres; ``approach_base`` is the direction the
tool moves along to reach the point (the tool's +z at the pick), so a suction
cup approaches along the surface normal reversed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = ["Candidate", "tilt_deg"]

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class Candidate:
    """A place to pick a part, in the robot's base frame.

    Attributes:
        point_base_m: ``(3,)`` the pick point on the part's surface (suction), or between the finger
            tips' targets (jaw: the surface point the grasp is planned from).
        approach_base: ``(3,)`` unit direction of the tool's approach (tool +z at the pick).
        tool_kind: ``"suction"`` or ``"jaw"``.
        stage: the name of the stage that made or last changed it.
        score: the stage's confidence, larger is better (its own scale).
        class_name: the recognised part class, if the perception knows classes.
        camera: the camera the instance was seen in.
        mask: ``(H, W)`` bool, the instance's pixels in ``camera``'s colour image, if segmented.
        box_xywh: ``(4,)`` the instance's box in ``camera``'s image (x, y, width, height, pixels).
        closing_base: ``(3,)`` unit closing direction of a jaw grasp (None for suction).
        extras: stage-specific values (e.g. a pose estimate, a class id); read by later stages of the same
            recipe, never required by the loop.
    """

    point_base_m: np.ndarray
    approach_base: np.ndarray
    tool_kind: Literal["suction", "jaw"]
    stage: str
    score: float = 0.0
    class_name: str | None = None
    camera: str | None = None
    mask: np.ndarray | None = None
    box_xywh: np.ndarray | None = None
    closing_base: np.ndarray | None = None
    extras: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.asarray(self.point_base_m, float).reshape(3)
        a = np.asarray(self.approach_base, float).reshape(3)
        n = float(np.linalg.norm(a))
        if not (np.all(np.isfinite(p)) and np.isfinite(n) and n > 1e-9):
            raise ValueError(f"a candidate needs a finite point and a non-zero approach, got {p}, {a}")
        object.__setattr__(self, "point_base_m", p)
        object.__setattr__(self, "approach_base", a / n)
        if self.closing_base is not None:
            c = np.asarray(self.closing_base, float).reshape(3)
            object.__setattr__(self, "closing_base", c / np.linalg.norm(c))

    @classmethod
    def suction(cls, point_base_m: np.ndarray, normal_base: np.ndarray | None, stage: str, **kw) -> Candidate:
        """A suction candidate at a surface point with its outward normal (None: straight down)."""
        n = -DOWN if normal_base is None else np.asarray(normal_base, float)
        return cls(np.asarray(point_base_m, float), -n, "suction", stage, **kw)

    @property
    def normal_base(self) -> np.ndarray:
        """``(3,)`` the surface normal the approach implies (pointing out of the part)."""
        return -self.approach_base

    def but(self, stage: str, extras: Mapping[str, object] | None = None, **changes) -> Candidate:
        """A copy changed by ``stage``: fields replaced by ``changes``, ``extras`` merged into the old ones."""
        merged = {**self.extras, **(extras or {})}
        return dataclasses.replace(self, stage=stage, extras=merged, **changes)

    def summary(self) -> dict[str, object]:
        """Plain data for run records (no images)."""
        return {"point_base_m": [round(float(v), 5) for v in self.point_base_m],
                "approach_base": [round(float(v), 4) for v in self.approach_base],
                "tool_kind": self.tool_kind, "stage": self.stage, "score": round(float(self.score), 4),
                "class_name": self.class_name, "camera": self.camera, "tilt_deg": round(tilt_deg(self), 2)}


def tilt_deg(candidate: Candidate) -> float:
    """The angle between the approach and straight down, degrees (0: a top-down pick)."""
    return float(np.degrees(np.arccos(np.clip(float(candidate.approach_base @ DOWN), -1.0, 1.0))))
