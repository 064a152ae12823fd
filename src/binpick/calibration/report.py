"""The calibration report: per-view residuals, dropped views and the expected error at the bin floor.

Every calibration (camera, stereo, hand–eye) carries a :class:`CalibrationReport`;
:func:`report_summary` gives its JSON form, :func:`floor_error_warning` the
warning line when the expected error is too large. Metres and radians inside,
millimetres and degrees in the JSON.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["DEFAULT_WARN_MM", "ViewResidual", "DroppedView", "FloorError", "CalibrationReport",
           "report_summary", "floor_error_warning"]

#: Warn when the expected error at the bin floor (p95) is above this, millimetres.
DEFAULT_WARN_MM = 2.0


@dataclass(frozen=True)
class ViewResidual:
    """Residuals of one used view (None where the calibration has no such residual).

    Attributes:
        view: the photo's name (``left | right`` for a stereo pair).
        rms_px: RMS reprojection error, pixels (hand–eye: of the board where the solved
            chain of transforms puts it).
        translation_m: hand–eye only: distance of the board pose this view implies from the mean, metres.
        rotation_rad: hand–eye only: angle of that pose from the mean, radians.
    """

    view: str
    rms_px: float | None = None
    translation_m: float | None = None
    rotation_rad: float | None = None


@dataclass(frozen=True)
class DroppedView:
    """A view dropped as an outlier, and why (one line, with its residual and the limit)."""

    view: str
    reason: str


@dataclass(frozen=True)
class FloorError:
    """Expected error of a point at the working distance (the bin floor), from a bootstrap.

    The calibration was repeated on ``draws`` view sets drawn with replacement; each
    draw moves the 3-D point seen through each of a grid of pixels at the working
    distance (intrinsics: the back-projected point; poses: the point carried by the
    solved transform). The statistics are over all draws and grid points.

    Attributes:
        mean_m, p95_m, max_m: mean, 95th percentile and largest displacement, metres.
        distance_m: working distance (depth of the grid points in the camera frame), metres.
        draws: bootstrap draws that solved.
        method: ``"bootstrap"``.
    """

    mean_m: float
    p95_m: float
    max_m: float
    distance_m: float
    draws: int
    method: str = "bootstrap"

    @property
    def mean_mm(self) -> float:
        """Mean displacement, millimetres."""
        return 1e3 * self.mean_m

    @property
    def p95_mm(self) -> float:
        """95th percentile displacement, millimetres."""
        return 1e3 * self.p95_m

    @classmethod
    def from_displacements(cls, displacements_m: np.ndarray, distance_m: float,
                           method: str = "bootstrap") -> FloorError:
        """Statistics of ``(draws, points)`` displacements in metres."""
        d = np.asarray(displacements_m, dtype=np.float64)
        return cls(float(d.mean()), float(np.percentile(d, 95)), float(d.max()), float(distance_m),
                   int(d.shape[0]), method)


@dataclass(frozen=True)
class CalibrationReport:
    """What a calibration tells about its own quality.

    Attributes:
        per_view: residuals of each used view, input order.
        dropped: outlier views left out of the final solve (see :mod:`.outliers`).
        floor_error: expected error at the working distance, None when not estimated.
        rule: the outlier rule, as text (e.g. ``max(3 × median, median + 5·MAD, 0.3 px)``).
    """

    per_view: tuple[ViewResidual, ...]
    dropped: tuple[DroppedView, ...] = ()
    floor_error: FloorError | None = None
    rule: str = ""


def _view_dict(v: ViewResidual) -> dict[str, Any]:
    out: dict[str, Any] = {"view": v.view}
    if v.rms_px is not None:
        out["rms_px"] = float(v.rms_px)
    if v.translation_m is not None:
        out["translation_mm"] = 1e3 * float(v.translation_m)
    if v.rotation_rad is not None:
        out["rotation_deg"] = float(np.rad2deg(v.rotation_rad))
    return out


def report_summary(report: CalibrationReport | None) -> dict[str, Any] | None:
    """Plain-JSON form of a report (None for None).

    Returns:
        ``{"per_view": [{"view", "rms_px"[, "translation_mm", "rotation_deg"]}],
        "dropped": [{"view", "reason"}], "outlier_rule": str,
        "expected_floor_error_mm": {"mean", "p95", "max"} or None,
        "floor_distance_m": m or None, "method": "bootstrap" or None, "draws": int}``.
    """
    if report is None:
        return None
    fe = report.floor_error
    return {
        "per_view": [_view_dict(v) for v in report.per_view],
        "dropped": [{"view": d.view, "reason": d.reason} for d in report.dropped],
        "outlier_rule": report.rule,
        "expected_floor_error_mm": None if fe is None else
        {"mean": fe.mean_mm, "p95": fe.p95_mm, "max": 1e3 * fe.max_m},
        "floor_distance_m": None if fe is None else fe.distance_m,
        "method": None if fe is None else fe.method,
        "draws": 0 if fe is None else fe.draws,
    }


def floor_error_warning(report: CalibrationReport | None, warn_mm: float = DEFAULT_WARN_MM,
                        what: str = "calibration") -> str | None:
    """The warning line when the expected floor error's 95th percentile exceeds ``warn_mm``, else None."""
    fe = None if report is None else report.floor_error
    if fe is None or not fe.p95_mm > warn_mm:
        return None
    return (f"{what}: expected error at {fe.distance_m:.2f} m is {fe.mean_mm:.2f} mm (95 %: {fe.p95_mm:.2f} mm), "
            f"above {warn_mm:g} mm; add views (tilted, filling the image) or drop blurred ones")
