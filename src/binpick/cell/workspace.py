"""Software workspace limits of the tool centre point: pure geometry, no simulator.

The tool may move anywhere inside ``reach`` above the safe height
``low_z_m``; below it only inside one of the ``low_zones`` (the bin's and the
tray's interiors, shrunk by the tool's radius plus a margin). So the tool can
never touch a bin wall, a tray wall or the table, and a motion is checked
along its whole path, not only at its end: a move that would sweep the cup
through a wall is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


TRACKING_SLACK_M = 0.003
"""How far the measured tool may lie outside the commanded limits (the servo's lag, a guarded stop's halt)."""


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in the base frame, metres."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def contains(self, points_m: np.ndarray) -> np.ndarray:
        """(N,3) points → (N,) bool, True where a point lies inside (boundary included)."""
        p = np.atleast_2d(points_m)
        return np.all((p >= np.asarray(self.lo)) & (p <= np.asarray(self.hi)), axis=1)

    def grown(self, margin_m: float) -> Box:
        """The box with every face moved outwards by ``margin_m`` (inwards if negative)."""
        m = np.full(3, margin_m)
        return Box(tuple(np.asarray(self.lo) - m), tuple(np.asarray(self.hi) + m))


@dataclass(frozen=True)
class WorkspaceLimits:
    """Where the tool centre point may go, in the robot base frame."""

    reach: Box
    low_z_m: float
    low_zones: tuple[tuple[str, Box], ...] = ()

    def allowed(self, points_m: np.ndarray) -> np.ndarray:
        """(N,3) → (N,) bool: True where the tool may be."""
        p = _points(points_m)
        low_ok = np.zeros(len(p), dtype=bool)
        for _, box in self.low_zones:
            low_ok |= box.contains(p)
        return self.reach.contains(p) & ((p[:, 2] >= self.low_z_m) | low_ok)

    def violation(self, points_m: np.ndarray) -> str | None:
        """Why the first offending point of a path breaks the limits, or None if none does.

        Args:
            points_m: (N,3) tool positions along a path, base frame, metres.
        """
        p = _points(points_m)
        bad = ~self.allowed(p)
        if not bad.any():
            return None
        q = p[int(np.argmax(bad))]
        if not self.reach.contains(q)[0]:
            return f"tool position {_fmt(q)} is outside the reach box {_fmt(self.reach.lo)}..{_fmt(self.reach.hi)}"
        zones = ", ".join(n for n, _ in self.low_zones) or "none"
        return (
            f"tool position {_fmt(q)} is below the safe height {self.low_z_m:.3f} m outside the "
            f"zones where the tool may go low ({zones}); lift the tool first or stay clear of the walls"
        )

    def path_violation(self, points_m: np.ndarray, slack_m: float = TRACKING_SLACK_M) -> str | None:
        """:meth:`violation` of a move that starts where the tool is (``points_m[0]``). A tool that a guarded
        stop or the servo's lag left at most ``slack_m`` outside the limits may still move, judged by the limits
        loosened by ``slack_m`` (else it could never lift out again); from further out nothing moves."""
        p = _points(points_m)
        if slack_m > 0 and not self.allowed(p[:1])[0]:
            loose = self.tolerant(slack_m)
            if loose.allowed(p[:1])[0]:
                return loose.violation(p)
        return self.violation(p)

    def tolerant(self, tol_m: float) -> WorkspaceLimits:
        """Limits loosened by ``tol_m``: used to judge measured (not commanded) positions."""
        return WorkspaceLimits(
            self.reach.grown(tol_m),
            self.low_z_m - tol_m,
            tuple((n, b.grown(tol_m)) for n, b in self.low_zones),
        )

    def tightened(self, margin_m: float) -> WorkspaceLimits:
        """Limits drawn in by ``margin_m`` on every side: a commanded path that keeps inside them leaves the arm's
        tracking error (it cuts corners on fast straight moves) inside the real limits."""
        return self.tolerant(-margin_m)


def interior_box(center_xy_m, size_xy_m, shrink_m: float, floor_z_m: float, top_z_m: float) -> Box:
    """The box over a rectangle's inside (centre and ``(x, y)`` size, metres) shrunk by ``shrink_m`` on every
    side, from ``floor_z_m`` up to ``top_z_m``."""
    hx, hy = size_xy_m[0] / 2 - shrink_m, size_xy_m[1] / 2 - shrink_m
    cx, cy = center_xy_m
    return Box((cx - hx, cy - hy, floor_z_m), (cx + hx, cy + hy, top_z_m))


def limits_over_regions(reach: Box, low_z_m: float,
                        regions: tuple[tuple[str, tuple[float, float], tuple[float, float], float], ...],
                        shrink_m: float, press_m: float = 0.0) -> WorkspaceLimits:
    """Limits that let the tool low (below ``low_z_m``) only inside open boxes (a bin, a tray).

    Args:
        reach: where the tool may go at all.
        low_z_m: the safe height (a little above the highest rim).
        regions: ``(name, centre_xy_m, inner_size_xy_m, floor_z_m)`` of each box's inside.
        shrink_m: how far the tool's centre stays from a wall (its footprint radius plus a gap).
        press_m: how far below a floor a cup may be pressed (its bellows give).
    """
    return WorkspaceLimits(reach, low_z_m, tuple(
        (name, interior_box(c, size, shrink_m, floor - press_m, low_z_m)) for name, c, size, floor in regions))


def segment_points(p0_m: np.ndarray, p1_m: np.ndarray, step_m: float = 0.004) -> np.ndarray:
    """Points at most ``step_m`` apart along the segment p0 → p1, both ends included: (N,3)."""
    p0, p1 = np.asarray(p0_m, float), np.asarray(p1_m, float)
    n = max(2, int(np.ceil(np.linalg.norm(p1 - p0) / step_m)) + 1)
    return p0 + np.linspace(0.0, 1.0, n)[:, None] * (p1 - p0)


def _points(points_m: np.ndarray) -> np.ndarray:
    p = np.atleast_2d(np.asarray(points_m, dtype=float))
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points_m must have shape (N, 3), got {np.shape(points_m)}")
    return p


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ") m"
