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

from binpick.calibration.board import board_object_points, check_board
from binpick.calibration.camera_calibration import MIN_VIEWS, CameraCalibration, pose_from_rvec_tvec
from binpick.calibration.views import ImageSource, SkippedView, detect_board_views
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import _check_T, compose, invert_T, make_T, rotation_angle_between

__all__ = ["HAND_EYE_METHODS", "HandEyeCalibration", "calibrate_hand_eye", "calibrate_eye_to_hand", "board_poses"]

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
    """

    T: np.ndarray
    frame: str
    T_fixed_board: np.ndarray
    method: str
    residual_translation_m: tuple[float, ...]
    residual_rotation_rad: tuple[float, ...]
    used: tuple[str, ...]
    skipped: tuple[SkippedView, ...]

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


def _intrinsics(cal: CameraCalibration | CameraIntrinsics) -> CameraIntrinsics:
    return cal.intrinsics if isinstance(cal, CameraCalibration) else cal


def board_poses(
    image_paths: Sequence[ImageSource], board: tuple[int, int], square_m: float,
    cal: CameraCalibration | CameraIntrinsics,
) -> tuple[list[np.ndarray | None], list[str], list[SkippedView]]:
    """``T_camera_board`` of each photo by ``cv2.solvePnP`` (None where skipped), names, skipped."""
    intr = _intrinsics(cal)
    views, skipped = detect_board_views(image_paths, board)
    obj = board_object_points(*check_board(board), square_m)
    poses: list[np.ndarray | None] = []
    names: list[str] = []
    for v in views:
        if v is None:
            poses.append(None)
            names.append("")
            continue
        if v.image_size != (intr.width, intr.height):
            raise CalibrationError(f"{v.name} is {v.image_size[0]}x{v.image_size[1]} but the calibration is for "
                                   f"{intr.width}x{intr.height}; use the calibration of this camera")
        ok, rvec, tvec = cv2.solvePnP(obj, v.corners_px, intr.K, np.asarray(intr.dist), flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            poses.append(None)
            names.append("")
            skipped.append(SkippedView(v.name, "solvePnP found no board pose"))
            continue
        poses.append(pose_from_rvec_tvec(rvec, tvec))
        names.append(v.name)
    return poses, names, skipped


def _mean_pose(Ts: Sequence[np.ndarray]) -> np.ndarray:
    U, _, Vt = np.linalg.svd(sum(T[:3, :3] for T in Ts))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return make_T(R, np.mean([T[:3, 3] for T in Ts], axis=0))


def _solve(
    T_base_tool_list: Sequence[np.ndarray], image_paths: Sequence[ImageSource], board: tuple[int, int],
    square_m: float, cal: CameraCalibration | CameraIntrinsics, method: str, eye_in_hand: bool,
) -> HandEyeCalibration:
    if method not in HAND_EYE_METHODS:
        raise CalibrationError(f"unknown hand-eye method {method!r}; valid: {', '.join(HAND_EYE_METHODS)}")
    if len(T_base_tool_list) != len(image_paths):
        raise CalibrationError(f"{len(T_base_tool_list)} tool poses but {len(image_paths)} photos; "
                               "record one T_base_tool per photo")
    tools = [_check_T(T, f"T_base_tool_list[{i}]") for i, T in enumerate(T_base_tool_list)]
    cams, names, skipped = board_poses(image_paths, board, square_m, cal)
    keep = [i for i, T in enumerate(cams) if T is not None]
    if len(keep) < MIN_VIEWS:
        raise CalibrationError(f"only {len(keep)} photo(s) show the board ({len(skipped)} skipped), need at least "
                               f"{MIN_VIEWS}; take more photos at tool poses with different orientations")
    A = [tools[i] if eye_in_hand else invert_T(tools[i]) for i in keep]
    B = [cams[i] for i in keep]
    try:
        R, t = cv2.calibrateHandEye([a[:3, :3] for a in A], [a[:3, 3] for a in A],
                                    [b[:3, :3] for b in B], [b[:3, 3] for b in B], method=HAND_EYE_METHODS[method])
    except cv2.error as e:
        raise CalibrationError(f"OpenCV calibrateHandEye failed ({str(e).strip().splitlines()[-1]}); "
                               "vary the tool orientation between photos") from None
    X = make_T(np.asarray(R, dtype=np.float64), np.asarray(t, dtype=np.float64).reshape(3))
    boards = [compose(a, X, b) for a, b in zip(A, B)]  # T_base_board (or T_tool_board), one per view
    mean = _mean_pose(boards)
    res_t = tuple(float(np.linalg.norm(T[:3, 3] - mean[:3, 3])) for T in boards)
    res_r = tuple(rotation_angle_between(T[:3, :3], mean[:3, :3]) for T in boards)
    return HandEyeCalibration(X, "T_tool_camera" if eye_in_hand else "T_base_camera", mean, method,
                              res_t, res_r, tuple(names[i] for i in keep), tuple(skipped))


def calibrate_hand_eye(
    T_base_tool_list: Sequence[np.ndarray],
    image_paths: Sequence[ImageSource],
    board: tuple[int, int],
    square_m: float,
    cal: CameraCalibration | CameraIntrinsics,
    method: str = "park",
) -> HandEyeCalibration:
    """Eye-in-hand: the camera pose on the tool, ``T_tool_camera``.

    Args:
        T_base_tool_list: per photo, ``(4, 4)`` tool pose in the robot base frame (metres).
        image_paths: per photo, the board (fixed in the cell) seen by the tool camera.
        board: inner corners ``(cols, rows)``.
        square_m: square side in metres.
        cal: the camera's calibration or intrinsics.
        method: one of :data:`HAND_EYE_METHODS`.

    Returns:
        :class:`HandEyeCalibration` with ``frame == "T_tool_camera"``.
    """
    return _solve(T_base_tool_list, image_paths, board, square_m, cal, method, eye_in_hand=True)


def calibrate_eye_to_hand(
    T_base_tool_list: Sequence[np.ndarray],
    image_paths: Sequence[ImageSource],
    board: tuple[int, int],
    square_m: float,
    cal: CameraCalibration | CameraIntrinsics,
    method: str = "park",
) -> HandEyeCalibration:
    """Eye-to-hand: a fixed camera's pose in the base frame, ``T_base_camera``.

    Same arguments as :func:`calibrate_hand_eye`, but the board is held by the
    tool and the photos come from the fixed camera.

    Returns:
        :class:`HandEyeCalibration` with ``frame == "T_base_camera"``.
    """
    return _solve(T_base_tool_list, image_paths, board, square_m, cal, method, eye_in_hand=False)
