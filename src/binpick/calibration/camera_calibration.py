"""Single-camera calibration from checkerboard photos (OpenCV + the paper's k1, k2).

Frames and units: OpenCV camera frame (x right, y down, z forward), metres;
``T_camera_board`` maps board-frame points to the camera frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.board import board_object_points, check_board
from binpick.calibration.radial_lsq import normalized_corner_pairs, radial_k1k2_lsq
from binpick.calibration.views import BoardView, ImageSource, SkippedView, detect_board_views
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import make_T

__all__ = ["MIN_VIEWS", "CameraCalibration", "calibrate_camera", "calibrate_camera_from_views", "pose_from_rvec_tvec"]

MIN_VIEWS = 3


@dataclass(frozen=True, eq=False)
class CameraCalibration:
    """Result of :func:`calibrate_camera`.

    Attributes:
        intrinsics: K and ``(k1, k2, p1, p2, k3)`` from ``cv2.calibrateCamera``.
        rms_px: RMS reprojection error over all corners, pixels.
        T_camera_board: per used view, ``(4, 4)`` board pose in the camera frame (metres).
        used: names of the used views (paths as given, or ``image[i]``), input order.
        skipped: views not used, each with its reason.
        corners_px: per used view, ``(cols*rows, 2)`` detected corner pixels.
        per_view_rms_px: per used view, RMS reprojection error in pixels.
        k1_lsq, k2_lsq: the paper's eq. (3)–(5) radial coefficients (linear
            least squares with OpenCV's K and poses, no tangential / k3 terms).
        board: inner corners ``(cols, rows)``.
        square_m: square side in metres.
    """

    intrinsics: CameraIntrinsics
    rms_px: float
    T_camera_board: tuple[np.ndarray, ...]
    used: tuple[str, ...]
    skipped: tuple[SkippedView, ...]
    corners_px: tuple[np.ndarray, ...]
    per_view_rms_px: tuple[float, ...]
    k1_lsq: float
    k2_lsq: float
    board: tuple[int, int]
    square_m: float

    @property
    def views_used(self) -> int:
        """Number of views that went into the calibration."""
        return len(self.used)

    @property
    def views_skipped(self) -> int:
        """Number of views that were skipped."""
        return len(self.skipped)


def pose_from_rvec_tvec(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """``(4, 4)`` transform of an OpenCV Rodrigues vector (radians) and translation (metres)."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    return make_T(R, np.asarray(tvec, dtype=np.float64).reshape(3))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def calibrate_camera_from_views(
    views: Sequence[BoardView],
    board: tuple[int, int],
    square_m: float,
    skipped: Sequence[SkippedView] = (),
    flags: int = 0,
) -> CameraCalibration:
    """Calibrate from boards already found (see :func:`detect_board_views`).

    Args:
        views: at least :data:`MIN_VIEWS` views of one camera, all the same image size.
        board: inner corners ``(cols, rows)``.
        square_m: square side in metres.
        skipped: views skipped earlier, carried into the result.
        flags: ``cv2.calibrateCamera`` flags (0: estimate fx, fy, cx, cy, k1, k2, p1, p2, k3).

    Returns:
        The :class:`CameraCalibration`.
    """
    cols, rows = check_board(board)
    views = list(views)
    if len(views) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(views)} usable board view(s) ({len(skipped)} skipped), need at least {MIN_VIEWS}; "
            f"take more photos showing the whole {cols}x{rows} board sharply"
        )
    sizes = {v.image_size for v in views}
    if len(sizes) != 1:
        raise CalibrationError(f"views have different image sizes {sorted(sizes)}; calibrate each camera separately")
    width, height = sizes.pop()
    obj = board_object_points(cols, rows, square_m).astype(np.float32)
    obj_list = [obj] * len(views)
    img_list = [v.corners_px.astype(np.float32).reshape(-1, 1, 2) for v in views]
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj_list, img_list, (width, height), None, None, flags=flags)
    except cv2.error as e:
        raise CalibrationError(f"OpenCV calibrateCamera failed ({str(e).strip().splitlines()[-1]}); "
                               "check the board size and the photos") from None
    dist5 = np.zeros(5)
    dist = np.asarray(dist, dtype=np.float64).ravel()
    dist5[: min(5, dist.size)] = dist[:5]
    intr = CameraIntrinsics(width, height, K[0, 0], K[1, 1], K[0, 2], K[1, 2], tuple(dist5))
    poses = [pose_from_rvec_tvec(r, t) for r, t in zip(rvecs, tvecs)]
    per_view = []
    for o, uv, r, t in zip(obj_list, img_list, rvecs, tvecs):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        err = proj.reshape(-1, 2).astype(np.float64) - uv.reshape(-1, 2).astype(np.float64)
        per_view.append(float(np.sqrt(np.mean(np.sum(err**2, axis=1)))))
    xy, xy_d = normalized_corner_pairs(obj.astype(np.float64), [v.corners_px for v in views], poses, K)
    k1_lsq, k2_lsq = radial_k1k2_lsq(xy, xy_d)
    return CameraCalibration(
        intrinsics=intr,
        rms_px=float(rms),
        T_camera_board=tuple(_frozen(T) for T in poses),
        used=tuple(v.name for v in views),
        skipped=tuple(skipped),
        corners_px=tuple(_frozen(v.corners_px) for v in views),
        per_view_rms_px=tuple(per_view),
        k1_lsq=k1_lsq,
        k2_lsq=k2_lsq,
        board=(cols, rows),
        square_m=float(square_m),
    )


def calibrate_camera(
    image_paths: Sequence[ImageSource],
    board: tuple[int, int] = (7, 7),
    square_m: float = 0.025,
    flags: int = 0,
) -> CameraCalibration:
    """Calibrate one camera from checkerboard photos.

    Unreadable photos, photos of another size and photos where the board is
    not found are skipped and listed in ``skipped``; fewer than
    :data:`MIN_VIEWS` usable views raise :class:`CalibrationError`.

    Args:
        image_paths: photo files (or BGR/grey uint8 arrays) of the board.
        board: inner corners ``(cols, rows)``; a board of 8×8 squares is ``(7, 7)``.
        square_m: square side in metres (scales only the poses, not K or dist).
        flags: ``cv2.calibrateCamera`` flags.

    Returns:
        The :class:`CameraCalibration`.
    """
    if len(image_paths) == 0:
        raise CalibrationError("no calibration photos given; pass the checkerboard photo files")
    found, skipped = detect_board_views(image_paths, board)
    views = [v for v in found if v is not None]
    return calibrate_camera_from_views(views, board, square_m, skipped, flags)
