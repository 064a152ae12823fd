"""Stereo extrinsics of two calibrated cameras from simultaneous board photos.

``T_right_left`` maps points in the left camera frame to the right camera
frame (``p_right = R p_left + t``, OpenCV's ``stereoCalibrate`` convention);
metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.board import board_object_points, check_board
from binpick.calibration.camera_calibration import MIN_VIEWS, CameraCalibration
from binpick.calibration.views import ImageSource, SkippedView, detect_board_views, source_name
from binpick.errors import CalibrationError
from binpick.geometry.transforms import make_T

__all__ = ["StereoCalibration", "calibrate_stereo"]


@dataclass(frozen=True, eq=False)
class StereoCalibration:
    """Result of :func:`calibrate_stereo`.

    Attributes:
        R: ``(3, 3)`` rotation, left camera frame → right camera frame.
        t: ``(3,)`` translation in metres (left → right, in the right frame).
        baseline_m: ``|t|``, distance between the optical centres in metres.
        rms_px: RMS reprojection error over both cameras, pixels.
        used: ``(left, right)`` names of the used pairs.
        skipped: pairs not used, named ``left | right``, with the reason.
    """

    R: np.ndarray
    t: np.ndarray
    baseline_m: float
    rms_px: float
    used: tuple[tuple[str, str], ...]
    skipped: tuple[SkippedView, ...]

    @property
    def T_right_left(self) -> np.ndarray:
        """``(4, 4)`` transform from the left camera frame to the right one."""
        return make_T(self.R, self.t)


def calibrate_stereo(
    left_paths: Sequence[ImageSource],
    right_paths: Sequence[ImageSource],
    board: tuple[int, int],
    square_m: float,
    left_cal: CameraCalibration,
    right_cal: CameraCalibration,
) -> StereoCalibration:
    """Relative pose of two cameras with their intrinsics held fixed.

    Pairs where either photo is unusable or misses the board are skipped and
    listed. Use a board with one even and one odd corner count (e.g. 9×6) so
    that both cameras order the corners alike.

    Args:
        left_paths, right_paths: photos taken at the same instants, same length.
        board: inner corners ``(cols, rows)``.
        square_m: square side in metres (sets the scale of ``t``).
        left_cal, right_cal: each camera's calibration (from :func:`calibrate_camera`).

    Returns:
        The :class:`StereoCalibration`.
    """
    cols, rows = check_board(board)
    if len(left_paths) != len(right_paths):
        raise CalibrationError(
            f"{len(left_paths)} left but {len(right_paths)} right photos; give one right photo per left photo"
        )
    left, skipped_l = detect_board_views(left_paths, (cols, rows))
    right, skipped_r = detect_board_views(right_paths, (cols, rows))
    why_l = {s.name: s.reason for s in skipped_l}
    why_r = {s.name: s.reason for s in skipped_r}
    pairs, skipped = [], []
    for i, (vl, vr) in enumerate(zip(left, right)):
        if vl is not None and vr is not None:
            pairs.append((vl, vr))
            continue
        nl, nr = source_name(left_paths[i], i), source_name(right_paths[i], i)
        why = "; ".join(f"{side}: {w[n]}" for side, n, v, w in (("left", nl, vl, why_l), ("right", nr, vr, why_r))
                        if v is None)
        skipped.append(SkippedView(f"{nl} | {nr}", why))
    if len(pairs) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(pairs)} photo pair(s) show the {cols}x{rows} board in both cameras ({len(skipped)} skipped), "
            f"need at least {MIN_VIEWS}; take more pairs with the whole board in both views"
        )
    size_l, size_r = pairs[0][0].image_size, pairs[0][1].image_size
    for name, cal, size in (("left", left_cal, size_l), ("right", right_cal, size_r)):
        if (cal.intrinsics.width, cal.intrinsics.height) != size:
            raise CalibrationError(
                f"{name} calibration is for {cal.intrinsics.width}x{cal.intrinsics.height} images but the photos are "
                f"{size[0]}x{size[1]}; calibrate the {name} camera with photos of this size"
            )
    obj = board_object_points(cols, rows, square_m).astype(np.float32)
    obj_list = [obj] * len(pairs)
    img_l = [vl.corners_px.astype(np.float32).reshape(-1, 1, 2) for vl, _ in pairs]
    img_r = [vr.corners_px.astype(np.float32).reshape(-1, 1, 2) for _, vr in pairs]
    Kl, Dl = left_cal.intrinsics.K, np.asarray(left_cal.intrinsics.dist)
    Kr, Dr = right_cal.intrinsics.K, np.asarray(right_cal.intrinsics.dist)
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-9)
    try:
        rms, *_, R, T, _E, _F = cv2.stereoCalibrate(
            obj_list, img_l, img_r, Kl, Dl, Kr, Dr, size_l, flags=cv2.CALIB_FIX_INTRINSIC, criteria=criteria
        )
    except cv2.error as e:
        raise CalibrationError(f"OpenCV stereoCalibrate failed ({str(e).strip().splitlines()[-1]}); "
                               "check that left and right photos are paired in order") from None
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(T, dtype=np.float64).reshape(3)
    return StereoCalibration(R, t, float(np.linalg.norm(t)), float(rms),
                             tuple((vl.name, vr.name) for vl, vr in pairs), tuple(skipped))
