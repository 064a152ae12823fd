"""The JSON summaries of calibrations (what ``binpick calibrate`` writes as JSON)."""

from __future__ import annotations

from typing import Any

from binpick.calibration.camera_calibration import CameraCalibration
from binpick.calibration.hand_eye import HandEyeCalibration
from binpick.calibration.report import report_summary
from binpick.calibration.stereo import StereoCalibration
from binpick.calibration.target import TargetSpec

__all__ = ["calibration_summary", "target_summary", "stereo_summary", "hand_eye_summary"]


def target_summary(target: TargetSpec | None) -> dict[str, Any] | None:
    """``{"kind", "cols", "rows", "pitch_m"[, "marker_m", "dictionary"]}`` of a target (None for None)."""
    if target is None:
        return None
    out: dict[str, Any] = {"kind": target.kind, "cols": target.cols, "rows": target.rows, "pitch_m": target.pitch_m}
    if target.kind == "charuco":
        out.update(marker_m=target.marker_m, dictionary=target.dictionary)
    return out


def calibration_summary(cal: CameraCalibration) -> dict[str, Any]:
    """Plain-JSON summary of a camera calibration.

    Returns:
        ``{"rms": px, "fx", "fy", "cx", "cy": px, "dist": [k1, k2, p1, p2, k3],
        "k1_lsq", "k2_lsq": paper eq. (3)–(5), "views_used": int, "views_skipped": int,
        "target": see :func:`target_summary`, "report": see
        :func:`~binpick.calibration.report.report_summary`}``.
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
        "target": target_summary(cal.target),
        "report": report_summary(cal.report),
    }


def stereo_summary(st: StereoCalibration) -> dict[str, Any]:
    """Plain-JSON summary of a stereo calibration.

    Returns:
        ``{"R": 3x3, "t_m": [3], "baseline_m", "rms": px, "pairs_used", "pairs_skipped",
        "report": ...}``.
    """
    return {"R": st.R.tolist(), "t_m": st.t.ravel().tolist(), "baseline_m": st.baseline_m, "rms": st.rms_px,
            "pairs_used": len(st.used), "pairs_skipped": len(st.skipped), "report": report_summary(st.report)}


def hand_eye_summary(he: HandEyeCalibration) -> dict[str, Any]:
    """Plain-JSON summary of a hand–eye calibration.

    Returns:
        ``{he.frame: 4x4 (T_tool_camera or T_base_camera), "frame", "method", "views_used",
        "residual_translation_m_max", "residual_rotation_rad_max", "report": ...}``.
    """
    return {he.frame: he.T.tolist(), "frame": he.frame, "method": he.method, "views_used": len(he.used),
            "residual_translation_m_max": float(max(he.residual_translation_m, default=0.0)),
            "residual_rotation_rad_max": float(max(he.residual_rotation_rad, default=0.0)),
            "report": report_summary(he.report)}
