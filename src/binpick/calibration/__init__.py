"""Camera, stereo and hand–eye calibration from photos of a calibration target (OpenCV), and the
colour → depth pixel map of an RGB-D camera (seed 003 eq (1), measured in the cell: :mod:`.color_depth`;
stored: :mod:`.color_depth_storage`).

Targets (:mod:`.target`): chessboards (``(cols, rows)`` inner corners), ChArUco boards (partly hidden
views allowed), symmetric and asymmetric circle grids. Every calibration carries a report
(:mod:`.report`): per-view residuals, outlier views dropped (:mod:`.outliers`) and the expected error
at the bin floor (:mod:`.bootstrap`).

Metres and radians throughout; OpenCV camera frame and pixel convention (see
:mod:`binpick.geometry.camera`); ``T_a_b`` maps frame-b points to frame a.
"""

from binpick.calibration.board import board_object_points, find_board_corners
from binpick.calibration.color_depth_storage import (
    ColorDepthCalibration,
    load_color_depth_calibration,
    save_color_depth_calibration,
)
from binpick.calibration.camera_calibration import (
    DEFAULT_FLOOR_DISTANCE_M,
    MIN_VIEWS,
    CameraCalibration,
    calibrate_camera,
    calibrate_camera_from_views,
)
from binpick.calibration.bootstrap import DEFAULT_DRAWS
from binpick.calibration.hand_eye import (
    HAND_EYE_METHODS,
    BoardObservation,
    HandEyeCalibration,
    board_observations,
    board_poses,
    calibrate_eye_to_hand,
    calibrate_hand_eye,
    hand_eye_from_observations,
)
from binpick.calibration.outliers import OutlierRule
from binpick.calibration.radial_lsq import normalized_corner_pairs, radial_k1k2_lsq
from binpick.calibration.report import (
    DEFAULT_WARN_MM,
    CalibrationReport,
    DroppedView,
    FloorError,
    ViewResidual,
    floor_error_warning,
    report_summary,
)
from binpick.calibration.stereo import StereoCalibration, calibrate_stereo, calibrate_stereo_from_views
from binpick.calibration.storage import CalibrationFile, load_calibration, load_intrinsics, save_calibration
from binpick.calibration.summary import calibration_summary, hand_eye_summary, stereo_summary, target_summary
from binpick.calibration.target import TARGET_KINDS, TargetSpec, as_target, target_object_points
from binpick.calibration.target_detection import TargetDetection, detect_target
from binpick.calibration.views import BoardView, SkippedView, detect_board_views

__all__ = [
    "board_object_points", "find_board_corners",
    "ColorDepthCalibration", "load_color_depth_calibration", "save_color_depth_calibration",
    "DEFAULT_FLOOR_DISTANCE_M", "MIN_VIEWS", "CameraCalibration", "calibrate_camera", "calibrate_camera_from_views",
    "DEFAULT_DRAWS",
    "HAND_EYE_METHODS", "BoardObservation", "HandEyeCalibration", "board_observations", "board_poses",
    "calibrate_eye_to_hand", "calibrate_hand_eye", "hand_eye_from_observations",
    "OutlierRule",
    "normalized_corner_pairs", "radial_k1k2_lsq",
    "DEFAULT_WARN_MM", "CalibrationReport", "DroppedView", "FloorError", "ViewResidual", "floor_error_warning",
    "report_summary",
    "StereoCalibration", "calibrate_stereo", "calibrate_stereo_from_views",
    "CalibrationFile", "load_calibration", "load_intrinsics", "save_calibration",
    "calibration_summary", "hand_eye_summary", "stereo_summary", "target_summary",
    "TARGET_KINDS", "TargetSpec", "as_target", "target_object_points",
    "TargetDetection", "detect_target",
    "BoardView", "SkippedView", "detect_board_views",
]
