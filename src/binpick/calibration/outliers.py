"""Robust rejection of calibration views whose residual is far above the others'.

A view is an outlier when its residual ``r`` (reprojection RMS in pixels, a
hand–eye translation in metres…) exceeds

    limit = max(factor · median, median + mad_k · MAD, floor)

over all views (MAD: median absolute deviation from the median). The median
and MAD ignore the outliers themselves, so one bad view (a wrongly found
board, a blurred photo, a robot pose recorded for the wrong photo) stands out;
``floor`` keeps views whose residual is small in absolute terms.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["OutlierRule", "outlier_limit", "outlier_views", "PX_RULE", "TRANSLATION_RULE", "ROTATION_RULE"]


@dataclass(frozen=True)
class OutlierRule:
    """``limit = max(factor · median, median + mad_k · MAD, floor)``, in the residual's unit.

    Attributes:
        factor: multiple of the median residual.
        mad_k: MADs above the median.
        floor: the limit is never lower than this.
    """

    factor: float = 3.0
    mad_k: float = 5.0
    floor: float = 0.0

    def describe(self, unit: str) -> str:
        """One-line statement of the rule, e.g. ``max(3 × median, median + 5·MAD, 0.3 px)``."""
        return f"max({self.factor:g} × median, median + {self.mad_k:g}·MAD, {self.floor:g} {unit})"


#: Reprojection RMS of a view, pixels.
PX_RULE = OutlierRule(floor=0.3)
#: Hand–eye: distance of a view's implied board pose from the mean, metres.
TRANSLATION_RULE = OutlierRule(floor=1e-3)
#: Hand–eye: angle of a view's implied board pose from the mean, radians.
ROTATION_RULE = OutlierRule(floor=np.deg2rad(0.2))


def outlier_limit(values: Sequence[float], rule: OutlierRule = PX_RULE) -> float:
    """The rule's limit over ``values`` (``(N,)`` finite residuals, N ≥ 1)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        return float("inf")
    med = float(np.median(v))
    mad = float(np.median(np.abs(v - med)))
    return max(rule.factor * med, med + rule.mad_k * mad, rule.floor)


def outlier_views(values: Sequence[float], rule: OutlierRule = PX_RULE,
                  keep_at_least: int = 0) -> tuple[list[int], float]:
    """Indices of the outlier views, worst first, and the limit.

    Args:
        values: ``(N,)`` per-view residuals (NaN counts as an outlier).
        rule: the :class:`OutlierRule`.
        keep_at_least: never flag so many that fewer than this many views remain
            (the worst are flagged first).

    Returns:
        ``(indices, limit)``.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    finite = np.isfinite(v)
    limit = outlier_limit(v[finite], rule)
    bad = np.flatnonzero(~finite | (v > limit))
    bad = bad[np.argsort(-np.where(np.isfinite(v[bad]), v[bad], np.inf), kind="stable")]
    room = max(0, len(v) - int(keep_at_least))
    return [int(i) for i in bad[:room]], limit
