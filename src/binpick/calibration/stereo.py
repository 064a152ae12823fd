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

from binpick.calibration.bootstrap import DEFAULT_DRAWS, bootstrap, floor_points, pose_displacements
from binpick.calibration.camera_calibration import DEFAULT_FLOOR_DISTANCE_M, MIN_VIEWS, CameraCalibration
from binpick.calibration.outliers import PX_RULE, OutlierRule, outlier_views
from binpick.calibration.report import CalibrationReport, DroppedView, FloorError, ViewResidual
from binpick.calibration.target import MIN_CHARUCO_CORNERS, TargetSpec, as_target
from binpick.calibration.target_detection import spread_ok
from binpick.calibration.views import BoardView, ImageSource, SkippedView, detect_board_views, source_name
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import make_T

__all__ = ["StereoCalibration", "calibrate_stereo", "calibrate_stereo_from_views"]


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
        per_view_rms_px: per used pair, RMS reprojection error over both images, pixels.
        report: per-pair residuals, dropped outlier pairs, and the expected error of the right
            camera's pose at the working distance (bootstrap over the pairs).
    """

    R: np.ndarray
    t: np.ndarray
    baseline_m: float
    rms_px: float
    used: tuple[tuple[str, str], ...]
    skipped: tuple[SkippedView, ...]
    per_view_rms_px: tuple[float, ...] = ()
    report: CalibrationReport | None = None

    @property
    def T_right_left(self) -> np.ndarray:
        """``(4, 4)`` transform from the left camera frame to the right one."""
        return make_T(self.R, self.t)


def _intrinsics(cal: CameraCalibration | CameraIntrinsics) -> CameraIntrinsics:
    return cal.intrinsics if isinstance(cal, CameraCalibration) else cal


def _common_points(vl: BoardView, vr: BoardView, target: TargetSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """Object points and both images' pixels of the points seen in both views (matched by id), or why not."""
    il, ir = vl.point_ids(), vr.point_ids()
    common, jl, jr = np.intersect1d(il, ir, assume_unique=True, return_indices=True)
    if len(common) == target.point_count and not target.allows_partial:
        return vl.object_points(target), vl.corners_px, vr.corners_px
    obj = vl.object_points(target)[jl]
    if len(common) < MIN_CHARUCO_CORNERS or not spread_ok(obj, target.pitch_m):
        return f"only {len(common)} corner(s) seen in both images (need {MIN_CHARUCO_CORNERS}, not on one line)"
    return obj, vl.corners_px[jl], vr.corners_px[jr]


def _stereo_solve(obj: list[np.ndarray], img_l: list[np.ndarray], img_r: list[np.ndarray], Kl: np.ndarray,
                  Dl: np.ndarray, Kr: np.ndarray, Dr: np.ndarray,
                  size: tuple[int, int]) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """``cv2.stereoCalibrateExtended`` with fixed intrinsics: ``(rms, R, t, per-pair rms (N,))``."""
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-9)
    out = cv2.stereoCalibrateExtended(obj, img_l, img_r, Kl, Dl, Kr, Dr, size, None, None,
                                      flags=cv2.CALIB_FIX_INTRINSIC, criteria=criteria)
    rms, R, T, per_view = out[0], out[5], out[6], out[11]
    pv = np.asarray(per_view, dtype=np.float64).reshape(-1, 2)
    return (float(rms), np.asarray(R, dtype=np.float64), np.asarray(T, dtype=np.float64).reshape(3),
            np.sqrt(np.mean(pv**2, axis=1)))


def calibrate_stereo_from_views(
    pairs: Sequence[tuple[BoardView, BoardView]],
    board: tuple[int, int] | TargetSpec,
    square_m: float | None,
    left_cal: CameraCalibration | CameraIntrinsics,
    right_cal: CameraCalibration | CameraIntrinsics,
    skipped: Sequence[SkippedView] = (),
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float = DEFAULT_FLOOR_DISTANCE_M,
    seed: int = 0,
    outlier_rule: OutlierRule = PX_RULE,
) -> StereoCalibration:
    """Relative pose of two cameras from views already found (see :func:`calibrate_stereo`).

    Args:
        pairs: ``(left, right)`` views of the target taken at the same instants.
        board, square_m: the target (a chessboard ``(cols, rows)`` and its square, or a spec and None).
        left_cal, right_cal: each camera's calibration or intrinsics (held fixed).
        skipped: pairs skipped earlier, carried into the result.
        drop_outliers: drop pairs whose RMS is an outlier (:mod:`.outliers`) and solve again once.
        draws: bootstrap draws for the expected error (0: not estimated).
        floor_distance_m: depth of the grid points, in the left camera, of the expected error.
        seed: seed of the bootstrap draws.
        outlier_rule: the outlier rule on per-pair RMS, pixels.
    """
    target = as_target(board, square_m)
    cols, rows = target.board
    skipped = list(skipped)
    used_pairs, obj, img_l, img_r = [], [], [], []
    for vl, vr in pairs:
        pts = _common_points(vl, vr, target)
        if isinstance(pts, str):
            skipped.append(SkippedView(f"{vl.name} | {vr.name}", pts))
            continue
        used_pairs.append((vl, vr))
        obj.append(pts[0].astype(np.float32))
        img_l.append(pts[1].astype(np.float32).reshape(-1, 1, 2))
        img_r.append(pts[2].astype(np.float32).reshape(-1, 1, 2))
    what = f"the {cols}x{rows} board" if target.kind == "chessboard" else f"the {target.describe()}"
    if len(used_pairs) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(used_pairs)} photo pair(s) show {what} in both cameras ({len(skipped)} skipped), "
            f"need at least {MIN_VIEWS}; take more pairs with the whole board in both views"
        )
    size_l, size_r = used_pairs[0][0].image_size, used_pairs[0][1].image_size
    intr_l, intr_r = _intrinsics(left_cal), _intrinsics(right_cal)
    for name, intr, size in (("left", intr_l, size_l), ("right", intr_r, size_r)):
        if (intr.width, intr.height) != size:
            raise CalibrationError(
                f"{name} calibration is for {intr.width}x{intr.height} images but the photos are "
                f"{size[0]}x{size[1]}; calibrate the {name} camera with photos of this size"
            )
    Kl, Dl = intr_l.K, np.asarray(intr_l.dist)
    Kr, Dr = intr_r.K, np.asarray(intr_r.dist)

    def solve(o: list[np.ndarray], a: list[np.ndarray], b: list[np.ndarray]):
        try:
            return _stereo_solve(o, a, b, Kl, Dl, Kr, Dr, size_l)
        except cv2.error as e:
            raise CalibrationError(f"OpenCV stereoCalibrate failed ({str(e).strip().splitlines()[-1]}); "
                                   "check that left and right photos are paired in order") from None

    rms, R, t, per_pair = solve(obj, img_l, img_r)
    dropped: list[DroppedView] = []
    if drop_outliers:
        bad, limit = outlier_views(per_pair, outlier_rule, keep_at_least=MIN_VIEWS)
        if bad:
            dropped = [DroppedView(f"{used_pairs[i][0].name} | {used_pairs[i][1].name}",
                                   f"reprojection rms {per_pair[i]:.3f} px above the limit {limit:.3f} px "
                                   f"({outlier_rule.describe('px')} over the pairs)") for i in bad]
            keep = [i for i in range(len(used_pairs)) if i not in set(bad)]
            used_pairs = [used_pairs[i] for i in keep]
            obj, img_l, img_r = [obj[i] for i in keep], [img_l[i] for i in keep], [img_r[i] for i in keep]
            rms, R, t, per_pair = solve(obj, img_l, img_r)
    T = make_T(R, t)
    floor: FloorError | None = None
    if draws > 0:
        def one(idx: np.ndarray) -> np.ndarray:
            _, Rd, td, _ = _stereo_solve([obj[i] for i in idx], [img_l[i] for i in idx], [img_r[i] for i in idx],
                                         Kl, Dl, Kr, Dr, size_l)
            return make_T(Rd, td)

        found = bootstrap(one, len(obj), draws, seed, min_distinct=MIN_VIEWS)
        if len(found) >= max(2, draws // 2):
            floor = FloorError.from_displacements(
                pose_displacements(T, found, floor_points(intr_l, floor_distance_m)), floor_distance_m)
    names = tuple((vl.name, vr.name) for vl, vr in used_pairs)
    report = CalibrationReport(
        per_view=tuple(ViewResidual(f"{a} | {b}", rms_px=float(r)) for (a, b), r in zip(names, per_pair)),
        dropped=tuple(dropped), floor_error=floor, rule=outlier_rule.describe("px") if drop_outliers else "")
    return StereoCalibration(R, t, float(np.linalg.norm(t)), float(rms), names, tuple(skipped),
                             tuple(float(r) for r in per_pair), report)


def calibrate_stereo(
    left_paths: Sequence[ImageSource],
    right_paths: Sequence[ImageSource],
    board: tuple[int, int] | TargetSpec,
    square_m: float | None = None,
    left_cal: CameraCalibration | CameraIntrinsics | None = None,
    right_cal: CameraCalibration | CameraIntrinsics | None = None,
    *,
    drop_outliers: bool = True,
    draws: int = DEFAULT_DRAWS,
    floor_distance_m: float = DEFAULT_FLOOR_DISTANCE_M,
    seed: int = 0,
) -> StereoCalibration:
    """Relative pose of two cameras with their intrinsics held fixed.

    Pairs where either photo is unusable or misses the target are skipped and
    listed. Use a board with one even and one odd corner count (e.g. 9×6) so
    that both cameras order the corners alike; a ChArUco board's corners are
    matched by id (the corners seen in both images, at least 6, make the pair).

    Args:
        left_paths, right_paths: photos taken at the same instants, same length.
        board: a chessboard's inner corners ``(cols, rows)``, or a :class:`TargetSpec`.
        square_m: a chessboard's square side in metres (sets the scale of ``t``); None with a spec.
        left_cal, right_cal: each camera's calibration (from :func:`calibrate_camera`) or intrinsics.
        drop_outliers, draws, floor_distance_m, seed: as :func:`calibrate_stereo_from_views`.

    Returns:
        The :class:`StereoCalibration`.
    """
    if left_cal is None or right_cal is None:
        raise CalibrationError("calibrate_stereo needs left_cal and right_cal; calibrate each camera first")
    target = as_target(board, square_m)
    if len(left_paths) != len(right_paths):
        raise CalibrationError(
            f"{len(left_paths)} left but {len(right_paths)} right photos; give one right photo per left photo"
        )
    left, skipped_l = detect_board_views(left_paths, target)
    right, skipped_r = detect_board_views(right_paths, target)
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
    return calibrate_stereo_from_views(pairs, target, None, left_cal, right_cal, skipped, drop_outliers=drop_outliers,
                                       draws=draws, floor_distance_m=floor_distance_m, seed=seed)
