"""What a conformance check is.

A :class:`Check` is a named function of the run's shared state (:class:`Run`) that
returns a one-line detail, or fails with :class:`CheckFailed` (:func:`require`)
naming what was wrong. A check that ``moves`` the arm or the fingers is skipped
without ``allow_motion``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell

__all__ = ["CheckFailed", "require", "Run", "Check"]


class CheckFailed(Exception):
    """Raised inside a check: its message is the check's detail."""


def require(ok: object, message: str) -> None:
    if not ok:
        raise CheckFailed(message)


@dataclass
class Run:
    """State shared by the checks of one run (the home pose, once measured)."""

    cell: Cell
    floor_seals: bool | None
    time_tol_s: float
    home_pose: np.ndarray | None = None


@dataclass(frozen=True)
class Check:
    name: str
    run: Callable[[Run], str]
    moves: bool = False  # moves the arm or the fingers: skipped without allow_motion
