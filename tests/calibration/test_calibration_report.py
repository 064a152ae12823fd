"""The calibration report: outlier views dropped and named, and the expected error at the bin floor.

Corners are projected (not rendered) through a known camera with 0.1 px noise, so these run in a
second or two.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

from binpick.calibration import (
    BoardObservation,
    BoardView,
    CalibrationReport,
    FloorError,
    OutlierRule,
    calibrate_camera_from_views,
    calibration_summary,
    floor_error_warning,
    hand_eye_from_observations,
    hand_eye_summary,
    report_summary,
)
from binpick.calibration.bootstrap import resample_views
from binpick.calibration.outliers import outlier_limit, outlier_views
from binpick.calibration.synthetic import sample_board_poses
from binpick.calibration.target import TargetSpec, target_object_points
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import compose, invert_T, make_T, rotation_about_axis, transform_points

TRUE = CameraIntrinsics(640, 480, 620.0, 615.0, 322.0, 238.0, (-0.28, 0.09, 0.0, 0.0, 0.0))
TARGET = TargetSpec("chessboard", 9, 6, 0.03)
NOISE_PX = 0.1


def _views(poses: list[np.ndarray], rng: np.random.Generator, corrupt: dict[int, float] | None = None):
    obj = target_object_points(TARGET)
    views = []
    for i, T in enumerate(poses):
        uv = project_points(transform_points(T, obj), TRUE) + rng.normal(0.0, NOISE_PX, (len(obj), 2))
        if corrupt and i in corrupt:
            uv = uv + rng.normal(0.0, corrupt[i], uv.shape)
        views.append(BoardView(i, f"view{i:02d}", uv, (TRUE.width, TRUE.height)))
    return views


@pytest.fixture(scope="module")
def poses() -> list[np.ndarray]:
    return sample_board_poses(13, TARGET.board, TARGET.pitch_m, [(TRUE, np.eye(4))], np.random.default_rng(4))


def test_outlier_rule():
    v = [0.20, 0.21, 0.19, 0.22, 0.20, 1.5, 0.18]
    lim = outlier_limit(v, OutlierRule())
    assert lim == pytest.approx(3 * 0.20)
    assert outlier_views(v, OutlierRule()) == ([5], pytest.approx(lim))
    assert outlier_views(v, OutlierRule(floor=2.0))[0] == []
    assert outlier_views([1.0, 1.1, 8.0, 9.0, 0.9, 1.0], OutlierRule())[0] == [3, 2]  # the worst first
    assert outlier_views([1.0, 1.1, 8.0, 9.0, 0.9, 1.0], OutlierRule(), keep_at_least=5)[0] == [3]
    sets = resample_views(5, 10, seed=1, min_distinct=3)
    assert len(sets) == 10 and all(len(s) == 5 and len(set(s.tolist())) >= 3 for s in sets)


def test_a_corrupted_view_is_dropped_and_named(poses):
    views = _views(poses, np.random.default_rng(0), corrupt={6: 2.0})
    cal = calibrate_camera_from_views(views, TARGET, draws=0)
    rep = cal.report
    print(f"dropped {[(d.view, d.reason) for d in rep.dropped]}; fx {cal.intrinsics.fx:.2f} (true {TRUE.fx})")
    assert [d.view for d in rep.dropped] == ["view06"]
    assert "reprojection rms" in rep.dropped[0].reason and "above the limit" in rep.dropped[0].reason
    assert cal.views_used == 12 and "view06" not in cal.used and len(rep.per_view) == 12
    assert all(v.rms_px < 0.2 for v in rep.per_view)
    assert abs(cal.intrinsics.fx / TRUE.fx - 1) < 0.002
    kept = calibrate_camera_from_views(views, TARGET, draws=0, drop_outliers=False)
    assert kept.views_used == 13 and not kept.report.dropped and kept.rms_px > cal.rms_px


def test_expected_floor_error_grows_with_fewer_views(poses):
    views = _views(poses, np.random.default_rng(1))
    t0 = time.perf_counter()
    full = calibrate_camera_from_views(views, TARGET, draws=20, floor_distance_m=1.0, seed=0)
    t_full = time.perf_counter() - t0
    few = calibrate_camera_from_views(views[:5], TARGET, draws=20, floor_distance_m=1.0, seed=0)
    fe, fe_few = full.report.floor_error, few.report.floor_error
    print(f"expected floor error at 1 m: 13 views mean {fe.mean_mm:.3f} mm p95 {fe.p95_mm:.3f} mm "
          f"({fe.draws} draws, {t_full:.2f} s); 5 views mean {fe_few.mean_mm:.3f} mm p95 {fe_few.p95_mm:.3f} mm")
    assert fe.method == "bootstrap" and fe.draws == 20 and fe.distance_m == 1.0
    assert math.isfinite(fe.mean_mm) and 0.0 < fe.mean_mm <= fe.p95_mm
    assert fe_few.mean_mm > fe.mean_mm and fe_few.p95_mm > fe.p95_mm
    assert t_full < 5.0
    # the same seed gives the same estimate; twice the distance, about twice the error
    again = calibrate_camera_from_views(views, TARGET, draws=20, floor_distance_m=2.0, seed=0)
    assert again.report.floor_error.mean_mm == pytest.approx(2 * fe.mean_mm, rel=1e-6)
    s = calibration_summary(full)["report"]
    json.dumps(s)
    assert set(s) >= {"per_view", "dropped", "expected_floor_error_mm", "method", "floor_distance_m"}
    assert s["expected_floor_error_mm"]["mean"] == pytest.approx(fe.mean_mm) and len(s["per_view"]) == 13
    assert set(s["per_view"][0]) == {"view", "rms_px"} and s["dropped"] == []


def test_floor_error_warning_line():
    rep = CalibrationReport((), (), FloorError(1e-3, 2.5e-3, 3e-3, 1.0, 20))
    line = floor_error_warning(rep, 2.0, "overhead")
    assert line is not None and line.startswith("overhead: expected error at 1.00 m is 1.00 mm (95 %: 2.50 mm)")
    assert floor_error_warning(rep, 3.0) is None and floor_error_warning(CalibrationReport(()), 2.0) is None
    assert report_summary(None) is None


def _observations(poses_cam_board: list[np.ndarray], rng: np.random.Generator) -> list[BoardObservation]:
    import cv2

    obj = target_object_points(TARGET)
    out = []
    for i, T in enumerate(poses_cam_board):
        uv = project_points(transform_points(T, obj), TRUE) + rng.normal(0.0, NOISE_PX, (len(obj), 2))
        _, rvec, tvec = cv2.solvePnP(obj, uv, TRUE.K, np.asarray(TRUE.dist))
        R, _ = cv2.Rodrigues(rvec)
        out.append(BoardObservation(f"view{i:02d}", make_T(R, tvec.ravel()), obj, uv))
    return out


@pytest.mark.parametrize("eye_in_hand", [True, False], ids=["eye-in-hand", "eye-to-hand"])
def test_hand_eye_report_drops_a_wrong_tool_pose(poses, eye_in_hand):
    obs = _observations(poses, np.random.default_rng(2))
    X = make_T(rotation_about_axis(np.array([0.2, 0.1, 1.0]), 0.3), [0.03, -0.02, 0.08])
    fixed = make_T(rotation_about_axis(np.array([0.0, 0.0, 1.0]), 0.5), [0.01, 0.02, 0.05])
    if eye_in_hand:  # X = T_tool_camera, fixed = T_base_board; true board poses, noisy observations
        tools = [compose(fixed, invert_T(T), invert_T(X)) for T in poses]
    else:  # X = T_base_camera, fixed = T_tool_board
        tools = [compose(X, T, invert_T(fixed)) for T in poses]
    tools[3] = compose(tools[3], make_T(rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.deg2rad(3.0)), np.zeros(3)))
    he = hand_eye_from_observations(tools, obs, TRUE, "park", eye_in_hand, draws=20)
    err_mm = 1e3 * np.linalg.norm(he.T[:3, 3] - X[:3, 3])
    fe = he.report.floor_error
    depth = np.mean([transform_points(o.T_camera_board, o.object_points_m.mean(axis=0)[None])[0, 2]
                     for o in obs if o.name != "view03"])  # the mean board depth of the used views
    print(f"{he.frame}: dropped {[(d.view, d.reason) for d in he.report.dropped]}; translation error "
          f"{err_mm:.3f} mm; expected error at {fe.distance_m:.3f} m mean {fe.mean_mm:.3f} p95 {fe.p95_mm:.3f} mm")
    assert [d.view for d in he.report.dropped] == ["view03"] and "residual" in he.report.dropped[0].reason
    assert err_mm < 1.0 and len(he.used) == 12
    assert fe.distance_m == pytest.approx(depth, rel=1e-6) and 0.0 < fe.mean_mm < 2.0
    s = hand_eye_summary(he)
    assert he.frame in s and set(s["report"]["per_view"][0]) == {"view", "rms_px", "translation_mm", "rotation_deg"}
    assert s["report"]["per_view"][0]["rms_px"] < 1.0
