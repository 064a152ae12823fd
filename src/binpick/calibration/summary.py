"""The JSON summary of a camera calibration (what the CLI's camera calibration writes as JSON)."""

from __future__ import annotations

from typing import Any

from binpick.calibration.camera_calibration import CameraCalibration

__all__ = ["calibration_summary"]


def calibration_summary(cal: CameraCalibration) -> dict[str, Any]:
    """Plain-JSON summary of a calibration.

    Returns:
        ``{"rms": px, "fx", "fy", "cx", "cy": px, "dist": [k1, k2, p1, p2, k3],
        "k1_lsq", "k2_lsq": paper eq. (3)–(5), "views_used": int, "views_skipped": int}``.
    """
    intr = cal.intrinsics
    return {
        "rms": float(cal.rms_px),
        "fx": intr.fx,
        "fy": intr.fy,
        "cx": intr.cx,
        "cy": intr.cy,
        "dist": [float(v) for v in intr.dist],
        "k1_lsq": float(cal.k1_lsq),
        "k2_lsq": float(cal.k2_lsq),
        "views_used": cal.views_used,
        "views_skipped": cal.views_skipped,
    }
