"""Hand–eye calibration: where the camera sits on the tool (or in the cell).

* Eye-in-hand (camera on the tool, board fixed in the cell): solves
  ``T_tool_camera`` from ``T_base_tool`` (robot forward kinematics) and
  ``T_camera_board`` (``solvePnP`` of each photo) with ``cv2.calibrateHandEye``
  (its ``gripper2base`` is ``T_base_tool``, its ``target2cam`` is ``T_camera_board``).
* Eye-to-hand (camera fixed, board held by the tool): solves ``T_base_camera``
  by passing ``T_tool_base`` as ``gripper2base``.

All transforms ``T_a_b`` map frame-b points to frame a; metres, radians.
Use a board with one even and one odd corner count (e.g. 9×6) so its pose is
unambiguous.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.bootstrap import DEFAULT_DRAWS, bootstrap, floor_points, pose_displacements
from binpick.calibration.camera_calibration import MIN_VIEWS, CameraCalibration, pose_from_rvec_tvec
from binpick.calibration.outliers import ROTATION_RULE, TRANSLATION_RULE, OutlierRule, outlier_views
from binpick.calibration.report import CalibrationReport, DroppedView, FloorError, ViewResidual
from binpick.calibration.target import TargetSpec, as_target
from binpick.calibration.views import ImageSource, SkippedView, detect_board_views
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import _check_T, compose, invert_T, make_T, rotation_angle_between

__all__ = ["HAND_EYE_METHODS", "HandEyeCalibration", "BoardObservation", "calibrate_hand_eye",
           "calibrate_eye_to_hand", "hand_eye_from_observations", "board_poses", "board_observations"]

HAND_EYE_METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


@dataclass(frozen=True, eq=False)
class HandEyeCalibration:
    """Result of :func:`calibrate_hand_eye` / :func:`calibrate_eye_to_hand`.

    Attributes:
        T: ``(4, 4)`` the solved transform: ``T_tool_camera`` (eye-in-hand) or
            ``T_base_camera`` (eye-to-hand); see ``frame``.
        frame: ``"T_tool_camera"`` or ``"T_base_camera"``.
        T_fixed_board: ``(4, 4)`` mean board pose implied by the solution:
            ``T_base_board`` (eye-in-hand) or ``T_tool_board`` (eye-to-hand).
        method: OpenCV method name (one of :data:`HAND_EYE_METHODS`).
        residual_translation_m: per used view, distance of that view's board
            pose from the mean, metres.
        residual_rotation_rad: per used view, angle from the mean, radians.
        used: names of the used views.
        skipped: views not used, with the reason.
        report: per-view residuals (board reprojection where the solved chain puts it, px;
            the translation and rotation residuals), the outlier views dropped, and the
            expected error at the working distance (bootstrap of the solved transform
            over the views, intrinsics held; see :func:`hand_eye_from_observations`).
    """

    T: np.ndarray
    frame: str
    T_fixed_board: np.ndarray
    method: str
    residual_translation_m: tuple[float, ...]
    residual_rotation_rad: tuple[float, ...]
    used: tuple[str, ...]
    skipped: tuple[SkippedView, ...]
    report: CalibrationReport | None = None

    @property
    def T_tool_camera(self) -> np.ndarray:
        """Camera pose on the tool (eye-in-hand only)."""
        if self.frame != "T_tool_camera":
            raise CalibrationError("this is an eye-to-hand result; use .T_base_camera")
        return self.T

    @property
    def T_base_camera(self) -> np.ndarray:
        """Camera pose in the base frame (eye-to-hand only)."""
        if self.frame != "T_base_camera":
            raise CalibrationError("this is an eye-in-hand result; use .T_tool_camera")
        return self.T


@dataclass(frozen=True, eq=False)
class BoardObservation:
    """The target in one photo of a hand–eye session.

    Attributes:
        name: the photo's name.
        T_camera_board: ``(4, 4)`` target pose in the camera frame (``solvePnP``), metres.
        object_points_m: ``(N, 3)`` target-frame points seen, metres.
        image_points_px: ``(N, 2)`` their pixels.
    """

    name: str
    T_camera_board: np.ndarray
    object_points_m: np.ndarray
    image_points_px: np.ndarray


def _intrinsics(cal: CameraCalibration | CameraIntrinsics | None) -> CameraIntrinsics:
    if cal is None:
        raise CalibrationError("hand-eye calibration needs the camera's calibration or intrinsics; "
                               "calibrate the camera first")
    return cal.intrinsics if isinstance(cal, CameraCalibration) else cal


def board_observations(
    image_paths: Sequence[ImageSource], board: tuple[int, int] | TargetSpec, square_m: float | None,
    cal: CameraCalibration | CameraIntrinsics,
) -> tuple[list[BoardObservation | None], list[SkippedView]]:
    """The target's pose (``cv2.solvePnP``) and points in each photo (None where skipped), and the skipped."""
    intr = _intrinsics(cal)
    target = as_target(board, square_m)
    views, skipped = detect_board_views(image_paths, target)
    out: list[BoardObservation | None] = []
    for v in views:
        if v is None:
            out.append(None)
            continue
        if v.image_size != (intr.width, intr.height):
            raise CalibrationError(f"{v.name} is {v.image_size[0]}x{v.image_size[1]} but the calibration is for "
                                   f"{intr.width}x{intr.height}; use the calibration of this camera")
        obj = v.object_points(target)
        ok, rvec, tvec = cv2.solvePnP(obj, v.corners_px, intr.K, np.asarray(intr.dist), flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            out.append(None)
            skipped.append(SkippedView(v.name, "solvePnP found no board pose"))
            continue
        out.append(BoardObservation(v.name, pose_from_rvec_tvec(rvec, tvec), obj, v.corners_px))
    return out, skipped


def board_poses(
    image_paths: Sequence[ImageSource], board: tuple[int, int] | TargetSpec, square_m: float | None,
    cal: CameraCalibration | CameraIntrinsics,
) -> tuple[list[np.ndarray | None], list[str], list[SkippedView]]:
    """``T_camera_board`` of each photo by ``cv2.solvePnP`` (None where skipped), names, skipped."""
    obs, skipped = board_observations(image_paths, board, square_m, cal)
    return ([None if o is None else o.T_camera_board for o in obs], ["" if o is None else o.name for o in obs],
            skipped)


def _mean_pose(Ts: Sequence[np.ndarray]) -> np.ndarray:
    U, _, Vt = np.linalg.svd(sum(T[:3, :3] for T in Ts))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return make_T(R, np.mean([T[:3, 3] for T in Ts], axis=0))


def _solve_X(A: Sequence[np.ndarray], B: Sequence[np.ndarray], method: str) -> np.ndarray:
    """``X`` of ``A_i X B_i = const`` by ``cv2.calibrateHandEye`` (``A``: gripper2base, ``B``: target2cam)."""
    try:
        R, t = cv2.calibrateHandEye([a[:3, :3] for a in A], [a[:3, 3] for a in A],
                                    [b[:3, :3] for b in B], [b[:3, 3] for b in B], method=HAND_EYE_METHODS[method])
    except cv2.error as e:
        raise CalibrationError(f"OpenCV calibrateHandEye failed ({str(e).strip().splitlines()[-1]}); "
                               "vary the tool orientation between photos") from None
    X = make_T(np.asarray(R, dtype=np.float64), np.asarray(t, dtype=np.float64).reshape(3))
    if not np.all(np.isfinite(X)):
        raise CalibrationError("OpenCV calibrateHandEye gave no finite solution; vary the tool orientation "
                               "between photos")
    return X


def _residuals(A: Sequence[np.ndarray], B: Sequence[np.ndarray], X: np.ndarray, obs: Sequence[BoardObservation],
               intr: CameraIntrinsics) -> tuple[np.ndarray, list[float], list[float], list[float]]:
    """Mean fixed-board pose, and per view: translation (m), rotation (rad), chain reprojection RMS (px)."""
    boards = [compose(a, X, b) for a, b in zip(A, B)]  # T_base_board (or T_tool_board), one per view
    mean = _mean_pose(boards)
    res_t = [float(np.linalg.norm(T[:3, 3] - mean[:3, 3])) for T in boards]
    res_r = [rotation_angle_between(T[:3, :3], mean[:3, :3]) for T in boards]
    rms = []
    for a, o in zip(A, obs):
        pred = compose(invert_T(X), invert_T(a), mean)  # T_camera_board where the chain puts the board
        rvec, _ = cv2.Rodrigues(pred[:3, :3])
        uv, _ = cv2.projectPoints(o.object_points_m, rvec, pred[:3, 3], intr.K, np.asarray(intr.dist))
        rms.append(float(np.sqrt(np.mean(np.sum((uv.reshape(-1, 2) - o.image_points_px) ** 2, axis=1)))))
    return mean, res_t, res_r, rms


def hand_eye_from_observations(
    T_base_tool_list: Sequence[np.ndarray],
    observations: Sequence[BoardObservation | None],
    cal: CameraCalibration | CameraIntrinsics,
    method: str = "park",
    eye_in_hand: bool = True,
    skipped: Sequence[SkippedView] = (),
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float | None = None,
    seed: int = 0,
    translation_rule: OutlierRule = TRANSLATION_RULE,
    rotation_rule: OutlierRule = ROTATION_RULE,
) -> HandEyeCalibration:
    """Hand–eye solve from tool poses and board observations (None: that photo was skipped).

    Views whose implied board pose is an outlier in translation or rotation
    (:mod:`.outliers`: above ``max(3 × median, median + 5·MAD, 1 mm / 0.2°)``) are
    dropped, named in ``report.dropped``, and the transform solved again once. The
    expected error: ``draws`` re-solves on view sets drawn with replacement (seeded);
    each moves the points a grid of pixels sees at depth ``floor_distance_m`` (default:
    the mean depth of the board in the used views) by ``|X_draw p − X p|``.

    Args:
        T_base_tool_list: per photo, ``(4, 4)`` tool pose in the robot base frame (metres).
        observations: per photo, its :class:`BoardObservation` or None.
        cal: the camera's calibration or intrinsics.
        method: one of :data:`HAND_EYE_METHODS`.
        eye_in_hand: True: camera on the tool, board fixed (solves ``T_tool_camera``);
            False: camera fixed, board on the tool (solves ``T_base_camera``).
        skipped: photos skipped earlier, carried into the result.
        drop_outliers, draws, floor_distance_m, seed: see above.
        translation_rule, rotation_rule: the outlier rules (metres, radians).
    """
    if method not in HAND_EYE_METHODS:
        raise CalibrationError(f"unknown hand-eye method {method!r}; valid: {', '.join(HAND_EYE_METHODS)}")
    if len(T_base_tool_list) != len(observations):
        raise CalibrationError(f"{len(T_base_tool_list)} tool poses but {len(observations)} photos; "
                               "record one T_base_tool per photo")
    intr = _intrinsics(cal)
    tools = [_check_T(T, f"T_base_tool_list[{i}]") for i, T in enumerate(T_base_tool_list)]
    skipped = list(skipped)
    keep = [i for i, o in enumerate(observations) if o is not None]
    if len(keep) < MIN_VIEWS:
        raise CalibrationError(f"only {len(keep)} photo(s) show the board ({len(skipped)} skipped), need at least "
                               f"{MIN_VIEWS}; take more photos at tool poses with different orientations")
    obs = [observations[i] for i in keep]
    A = [tools[i] if eye_in_hand else invert_T(tools[i]) for i in keep]
    B = [o.T_camera_board for o in obs]
    X = _solve_X(A, B, method)
    mean, res_t, res_r, rms = _residuals(A, B, X, obs, intr)
    dropped: list[DroppedView] = []
    if drop_outliers:
        bad_t, lim_t = outlier_views(res_t, translation_rule, keep_at_least=MIN_VIEWS)
        bad_r, lim_r = outlier_views(res_r, rotation_rule, keep_at_least=MIN_VIEWS)
        bad = sorted(set(bad_t) | set(bad_r))
        if len(obs) - len(bad) >= MIN_VIEWS and bad:
            for i in bad:
                why = []
                if i in bad_t:
                    why.append(f"board translation residual {1e3 * res_t[i]:.2f} mm above the limit "
                               f"{1e3 * lim_t:.2f} mm")
                if i in bad_r:
                    why.append(f"board rotation residual {np.rad2deg(res_r[i]):.3f}° above the limit "
                               f"{np.rad2deg(lim_r):.3f}°")
                dropped.append(DroppedView(obs[i].name, "; ".join(why) + " (max(3 × median, median + 5·MAD, "
                                           "floor) over the views)"))
            good = [i for i in range(len(obs)) if i not in set(bad)]
            obs, A, B = [obs[i] for i in good], [A[i] for i in good], [B[i] for i in good]
            X = _solve_X(A, B, method)
            mean, res_t, res_r, rms = _residuals(A, B, X, obs, intr)
    if floor_distance_m is None:
        floor_distance_m = float(np.mean([(T @ np.append(o.object_points_m.mean(axis=0), 1.0))[2]
                                          for T, o in zip(B, obs)]))
    floor: FloorError | None = None
    if draws > 0:
        found = bootstrap(lambda idx: _solve_X([A[i] for i in idx], [B[i] for i in idx], method), len(obs), draws,
                          seed, min_distinct=MIN_VIEWS)
        if len(found) >= max(2, draws // 2):
            floor = FloorError.from_displacements(
                pose_displacements(X, found, floor_points(intr, floor_distance_m)), floor_distance_m)
    rule = (f"translation {translation_rule.describe('m')}; rotation {rotation_rule.describe('rad')}"
            if drop_outliers else "")
    report = CalibrationReport(
        per_view=tuple(ViewResidual(o.name, rms_px=r, translation_m=t, rotation_rad=a)
                       for o, r, t, a in zip(obs, rms, res_t, res_r)),
        dropped=tuple(dropped), floor_error=floor, rule=rule)
    return HandEyeCalibration(X, "T_tool_camera" if eye_in_hand else "T_base_camera", mean, method,
                              tuple(res_t), tuple(res_r), tuple(o.name for o in obs), tuple(skipped), report)


def _solve(
    T_base_tool_list: Sequence[np.ndarray], image_paths: Sequence[ImageSource], board: tuple[int, int] | TargetSpec,
    square_m: float | None, cal: CameraCalibration | CameraIntrinsics | None, method: str, eye_in_hand: bool,
    **options: object,
) -> HandEyeCalibration:
    if method not in HAND_EYE_METHODS:
        raise CalibrationError(f"unknown hand-eye method {method!r}; valid: {', '.join(HAND_EYE_METHODS)}")
    if len(T_base_tool_list) != len(image_paths):
        raise CalibrationError(f"{len(T_base_tool_list)} tool poses but {len(image_paths)} photos; "
                               "record one T_base_tool per photo")
    obs, skipped = board_observations(image_paths, board, square_m, _intrinsics(cal))
    return hand_eye_from_observations(T_base_tool_list, obs, _intrinsics(cal), method, eye_in_hand, skipped,
                                      **options)  # type: ignore[arg-type]


def calibrate_hand_eye(
    T_base_tool_list: Sequence[np.ndarray],
    image_paths: Sequence[ImageSource],
    board: tuple[int, int] | TargetSpec,
    square_m: float | None = None,
    cal: CameraCalibration | CameraIntrinsics | None = None,
    method: str = "park",
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float | None = None,
    seed: int = 0,
) -> HandEyeCalibration:
    """Eye-in-hand: the camera pose on the tool, ``T_tool_camera``.

    Args:
        T_base_tool_list: per photo, ``(4, 4)`` tool pose in the robot base frame (metres).
        image_paths: per photo, the target (fixed in the cell) seen by the tool camera.
        board: a chessboard's inner corners ``(cols, rows)``, or a :class:`TargetSpec`.
        square_m: a chessboard's square side in metres; None with a spec.
        cal: the camera's calibration or intrinsics.
        method: one of :data:`HAND_EYE_METHODS`.
        drop_outliers, draws, floor_distance_m, seed: as :func:`hand_eye_from_observations`.

    Returns:
        :class:`HandEyeCalibration` with ``frame == "T_tool_camera"``.
    """
    return _solve(T_base_tool_list, image_paths, board, square_m, cal, method, eye_in_hand=True,
                  drop_outliers=drop_outliers, draws=draws, floor_distance_m=floor_distance_m, seed=seed)


def calibrate_eye_to_hand(
    T_base_tool_list: Sequence[np.ndarray],
    image_paths: Sequence[ImageSource],
    board: tuple[int, int] | TargetSpec,
    square_m: float | None = None,
    cal: CameraCalibration | CameraIntrinsics | None = None,
    method: str = "park",
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float | None = None,
    seed: int = 0,
) -> HandEyeCalibration:
    """Eye-to-hand: a fixed camera's pose in the base frame, ``T_base_camera``.

    Same arguments as :func:`calibrate_hand_eye`, but the target is held by the
    tool (its pose on the tool, ``T_tool_board``, need not be known) and the
    photos come from the fixed camera.

    Returns:
        :class:`HandEyeCalibration` with ``frame == "T_base_camera"``.
    """
    return _solve(T_base_tool_list, image_paths, board, square_m, cal, method, eye_in_hand=False,
                  drop_outliers=drop_outliers, draws=draws, floor_distance_m=floor_distance_m, seed=seed)
