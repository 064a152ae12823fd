"""Camera, stereo and hand–eye calibration from checkerboard photos (OpenCV), and the colour → depth
pixel map of an RGB-D camera (seed 003 eq (1), measured in the cell: :mod:`.color_depth`; stored:
:mod:`.color_depth_storage`).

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
    MIN_VIEWS,
    CameraCalibration,
    calibrate_camera,
    calibrate_camera_from_views,
)
from binpick.calibration.hand_eye import (
    HAND_EYE_METHODS,
    HandEyeCalibration,
    calibrate_eye_to_hand,
    calibrate_hand_eye,
)
from binpick.calibration.radial_lsq import normalized_corner_pairs, radial_k1k2_lsq
from binpick.calibration.stereo import StereoCalibration, calibrate_stereo
from binpick.calibration.storage import CalibrationFile, load_calibration, load_intrinsics, save_calibration
from binpick.calibration.summary import calibration_summary
from binpick.calibration.views import BoardView, SkippedView, detect_board_views

__all__ = [
    "board_object_points", "find_board_corners",
    "ColorDepthCalibration", "load_color_depth_calibration", "save_color_depth_calibration",
    "MIN_VIEWS", "CameraCalibration", "calibrate_camera", "calibrate_camera_from_views",
    "HAND_EYE_METHODS", "HandEyeCalibration", "calibrate_eye_to_hand", "calibrate_hand_eye",
    "normalized_corner_pairs", "radial_k1k2_lsq",
    "StereoCalibration", "calibrate_stereo",
    "CalibrationFile", "load_calibration", "load_intrinsics", "save_calibration",
    "calibration_summary",
    "BoardView", "SkippedView", "detect_board_views",
]
