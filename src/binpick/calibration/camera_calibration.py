"""Single-camera calibration from photos of a calibration target (OpenCV + the paper's k1, k2).

The target is a chessboard ``(cols, rows)`` or any :class:`~binpick.calibration.target.TargetSpec`
(ChArUco views may show part of the board). Every result carries a
:class:`~binpick.calibration.report.CalibrationReport`: per-view RMS, the outlier
views dropped, and the expected error at the working distance (bootstrap).

Frames and units: OpenCV camera frame (x right, y down, z forward), metres;
``T_camera_board`` maps target-frame points to the camera frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.bootstrap import DEFAULT_DRAWS, bootstrap, intrinsics_displacements
from binpick.calibration.outliers import PX_RULE, OutlierRule, outlier_views
from binpick.calibration.radial_lsq import normalized_corner_pairs, radial_k1k2_lsq
from binpick.calibration.report import CalibrationReport, DroppedView, FloorError, ViewResidual
from binpick.calibration.target import TargetSpec, as_target
from binpick.calibration.views import BoardView, ImageSource, SkippedView, detect_board_views
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import make_T

__all__ = ["MIN_VIEWS", "DEFAULT_FLOOR_DISTANCE_M", "CameraCalibration", "calibrate_camera",
           "calibrate_camera_from_views", "pose_from_rvec_tvec"]

MIN_VIEWS = 3
#: Working distance of a camera's expected-error estimate by default, metres.
DEFAULT_FLOOR_DISTANCE_M = 1.0


@dataclass(frozen=True, eq=False)
class CameraCalibration:
    """Result of :func:`calibrate_camera`.

    Attributes:
        intrinsics: K and ``(k1, k2, p1, p2, k3)`` from ``cv2.calibrateCamera``.
        rms_px: RMS reprojection error over all corners, pixels.
        T_camera_board: per used view, ``(4, 4)`` board pose in the camera frame (metres).
        used: names of the used views (paths as given, or ``image[i]``), input order.
        skipped: views not used, each with its reason.
        corners_px: per used view, ``(N_i, 2)`` detected point pixels (a whole chessboard:
            ``cols*rows`` in OpenCV order).
        per_view_rms_px: per used view, RMS reprojection error in pixels.
        k1_lsq, k2_lsq: the paper's eq. (3)–(5) radial coefficients (linear
            least squares with OpenCV's K and poses, no tangential / k3 terms).
        board: the target's ``(cols, rows)`` (a chessboard's inner corners).
        square_m: the target's pitch in metres (a chessboard's square side).
        target: the calibration target (None in results made before targets existed: a chessboard).
        point_ids: per used view, ``(N_i,)`` ids of its points (rows of
            :func:`~binpick.calibration.target.target_object_points`); empty when not kept.
        report: per-view residuals, dropped outlier views and the expected error at the
            working distance (:class:`~binpick.calibration.report.CalibrationReport`).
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
    target: TargetSpec | None = None
    point_ids: tuple[np.ndarray, ...] = ()
    report: CalibrationReport | None = None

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


@dataclass(frozen=True, eq=False)
class _Solution:
    K: np.ndarray
    dist: np.ndarray
    rms_px: float
    rvecs: tuple[np.ndarray, ...]
    tvecs: tuple[np.ndarray, ...]
    per_view_rms_px: tuple[float, ...]


def _solve(obj_list: list[np.ndarray], img_list: list[np.ndarray], size: tuple[int, int], flags: int,
           guess: tuple[np.ndarray, np.ndarray] | None = None) -> _Solution:
    """``cv2.calibrateCamera`` on float32 ``(N_i, 3)`` / ``(N_i, 1, 2)`` lists, with per-view RMS."""
    K0, d0 = (None, None) if guess is None else (guess[0].copy(), guess[1].copy())
    f = flags | (cv2.CALIB_USE_INTRINSIC_GUESS if guess is not None else 0)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj_list, img_list, size, K0, d0, flags=f)
    per_view = []
    for o, uv, r, t in zip(obj_list, img_list, rvecs, tvecs):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        err = proj.reshape(-1, 2).astype(np.float64) - uv.reshape(-1, 2).astype(np.float64)
        per_view.append(float(np.sqrt(np.mean(np.sum(err**2, axis=1)))))
    return _Solution(np.asarray(K, dtype=np.float64), np.asarray(dist, dtype=np.float64).ravel(), float(rms),
                     tuple(rvecs), tuple(tvecs), tuple(per_view))


def _intrinsics(sol: _Solution, size: tuple[int, int]) -> CameraIntrinsics:
    dist5 = np.zeros(5)
    dist5[: min(5, sol.dist.size)] = sol.dist[:5]
    K = sol.K
    return CameraIntrinsics(size[0], size[1], K[0, 0], K[1, 1], K[0, 2], K[1, 2], tuple(dist5))


def _floor_error(obj_list: list[np.ndarray], img_list: list[np.ndarray], size: tuple[int, int], flags: int,
                 sol: _Solution, draws: int, distance_m: float, seed: int) -> FloorError | None:
    """Bootstrap of the intrinsics over the views (each draw starts at the full solution)."""
    if draws <= 0:
        return None
    intr = _intrinsics(sol, size)

    def solve(idx: np.ndarray) -> CameraIntrinsics:
        s = _solve([obj_list[i] for i in idx], [img_list[i] for i in idx], size, flags, (sol.K, sol.dist))
        return _intrinsics(s, size)

    found = bootstrap(solve, len(obj_list), draws, seed, min_distinct=MIN_VIEWS)
    if len(found) < max(2, draws // 2):
        return None
    return FloorError.from_displacements(intrinsics_displacements(intr, found, distance_m), distance_m)


def calibrate_camera_from_views(
    views: Sequence[BoardView],
    board: tuple[int, int] | TargetSpec,
    square_m: float | None = None,
    skipped: Sequence[SkippedView] = (),
    flags: int = 0,
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float = DEFAULT_FLOOR_DISTANCE_M,
    seed: int = 0,
    outlier_rule: OutlierRule = PX_RULE,
) -> CameraCalibration:
    """Calibrate from targets already found (see :func:`detect_board_views`).

    Views whose reprojection RMS is an outlier (:mod:`.outliers`: above
    ``max(3 × median, median + 5·MAD, 0.3 px)``) are dropped, named in
    ``report.dropped``, and the camera calibrated again once without them. The
    expected error at ``floor_distance_m`` comes from a bootstrap over the views
    (``draws`` recalibrations, seeded): the spread of the 3-D points that a grid of
    pixels back-projects to at that depth.

    Args:
        views: at least :data:`MIN_VIEWS` views of one camera, all the same image size.
        board: a chessboard's inner corners ``(cols, rows)``, or a :class:`TargetSpec`.
        square_m: a chessboard's square side in metres (default 0.025); None with a spec.
        skipped: views skipped earlier, carried into the result.
        flags: ``cv2.calibrateCamera`` flags (0: estimate fx, fy, cx, cy, k1, k2, p1, p2, k3).
        drop_outliers: drop outlier views and recalibrate once.
        draws: bootstrap draws for the expected floor error (0: not estimated).
        floor_distance_m: working distance of the expected error, metres.
        seed: seed of the bootstrap draws.
        outlier_rule: the outlier rule on per-view RMS, pixels.

    Returns:
        The :class:`CameraCalibration`.
    """
    target = as_target(board, square_m)
    cols, rows = target.board
    views = list(views)
    what = f"whole {cols}x{rows} board" if target.kind == "chessboard" else target.describe()
    if len(views) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(views)} usable board view(s) ({len(skipped)} skipped), need at least {MIN_VIEWS}; "
            f"take more photos showing the {what} sharply"
        )
    sizes = {v.image_size for v in views}
    if len(sizes) != 1:
        raise CalibrationError(f"views have different image sizes {sorted(sizes)}; calibrate each camera separately")
    size = sizes.pop()
    obj_list = [v.object_points(target).astype(np.float32) for v in views]
    img_list = [v.corners_px.astype(np.float32).reshape(-1, 1, 2) for v in views]

    def solve(obj: list[np.ndarray], img: list[np.ndarray]) -> _Solution:
        try:
            return _solve(obj, img, size, flags)
        except cv2.error as e:
            raise CalibrationError(f"OpenCV calibrateCamera failed ({str(e).strip().splitlines()[-1]}); "
                                   "check the board size and the photos") from None

    sol = solve(obj_list, img_list)
    dropped: list[DroppedView] = []
    if drop_outliers:
        bad, limit = outlier_views(sol.per_view_rms_px, outlier_rule, keep_at_least=MIN_VIEWS)
        if bad:
            dropped = [DroppedView(views[i].name, f"reprojection rms {sol.per_view_rms_px[i]:.3f} px above the "
                                   f"limit {limit:.3f} px ({outlier_rule.describe('px')} over the views)")
                       for i in bad]
            keep = [i for i in range(len(views)) if i not in set(bad)]
            views = [views[i] for i in keep]
            obj_list, img_list = [obj_list[i] for i in keep], [img_list[i] for i in keep]
            sol = solve(obj_list, img_list)
    intr = _intrinsics(sol, size)
    poses = [pose_from_rvec_tvec(r, t) for r, t in zip(sol.rvecs, sol.tvecs)]
    xy, xy_d = normalized_corner_pairs([o.astype(np.float64) for o in obj_list], [v.corners_px for v in views],
                                       poses, sol.K)
    k1_lsq, k2_lsq = radial_k1k2_lsq(xy, xy_d)
    report = CalibrationReport(
        per_view=tuple(ViewResidual(v.name, rms_px=r) for v, r in zip(views, sol.per_view_rms_px)),
        dropped=tuple(dropped),
        floor_error=_floor_error(obj_list, img_list, size, flags, sol, draws, floor_distance_m, seed),
        rule=outlier_rule.describe("px") if drop_outliers else "",
    )
    return CameraCalibration(
        intrinsics=intr,
        rms_px=sol.rms_px,
        T_camera_board=tuple(_frozen(T) for T in poses),
        used=tuple(v.name for v in views),
        skipped=tuple(skipped),
        corners_px=tuple(_frozen(v.corners_px) for v in views),
        per_view_rms_px=sol.per_view_rms_px,
        k1_lsq=k1_lsq,
        k2_lsq=k2_lsq,
        board=(cols, rows),
        square_m=target.pitch_m,
        target=target,
        point_ids=tuple(_frozen_ids(v.point_ids()) for v in views),
        report=report,
    )


def _frozen_ids(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.int64)
    a.setflags(write=False)
    return a


def calibrate_camera(
    image_paths: Sequence[ImageSource],
    board: tuple[int, int] | TargetSpec = (7, 7),
    square_m: float | None = None,
    flags: int = 0,
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float = DEFAULT_FLOOR_DISTANCE_M,
    seed: int = 0,
) -> CameraCalibration:
    """Calibrate one camera from photos of a calibration target.

    Unreadable photos, photos of another size and photos where the target is
    not found (a ChArUco board: fewer than 6 corners) are skipped and listed in
    ``skipped``; fewer than :data:`MIN_VIEWS` usable views raise
    :class:`CalibrationError`. Outlier views are dropped and the expected error
    at ``floor_distance_m`` estimated (see :func:`calibrate_camera_from_views`).

    Args:
        image_paths: photo files (or BGR/grey uint8 arrays) of the target.
        board: a chessboard's inner corners ``(cols, rows)`` (a board of 8×8 squares is
            ``(7, 7)``), or a :class:`~binpick.calibration.target.TargetSpec`.
        square_m: a chessboard's square side in metres (default 0.025; scales only the
            poses, not K or dist); None with a spec.
        flags: ``cv2.calibrateCamera`` flags.
        drop_outliers, draws, floor_distance_m, seed: as :func:`calibrate_camera_from_views`.

    Returns:
        The :class:`CameraCalibration`.
    """
    if len(image_paths) == 0:
        raise CalibrationError("no calibration photos given; pass the checkerboard photo files")
    target = as_target(board, square_m)
    found, skipped = detect_board_views(image_paths, target)
    views = [v for v in found if v is not None]
    return calibrate_camera_from_views(views, target, None, skipped, flags, drop_outliers=drop_outliers,
                                       draws=draws, floor_distance_m=floor_distance_m, seed=seed)
