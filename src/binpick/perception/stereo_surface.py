"""Dense stereo on the wrist pair: rectification, disparity, and a plane fit to a part's top face.

Seed 000 reads depth from the centroids' disparity only (eq 24) and claims the
tilt from the contour; a tilted part's tilt is not in its silhouette, so binpick
also fits a plane to the dense disparity inside the part's mask. The plane gives
the surface normal for the suction approach and the "top region" that separates a
part from the ones under it when their silhouettes touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.geometry.camera import CameraIntrinsics

__all__ = ["Rectification", "rectify", "disparity", "rectified_mask", "points_left"]


@dataclass(frozen=True)
class Rectification:
    """Rectifying maps of a pair and the matrices to get back to the left camera frame.

    Attributes:
        maps_left, maps_right: ``cv2.remap`` maps from rectified to raw pixels.
        R1: ``(3, 3)`` rotation from the left camera frame to the rectified left frame.
        Q: ``(4, 4)`` disparity-to-depth matrix of :func:`cv2.stereoRectify`.
        f_px: rectified focal length, pixels; baseline_m: metres.
    """

    maps_left: tuple[np.ndarray, np.ndarray]
    maps_right: tuple[np.ndarray, np.ndarray]
    R1: np.ndarray
    Q: np.ndarray
    f_px: float
    baseline_m: float


def rectify(left: CameraIntrinsics, right: CameraIntrinsics, T_right_left: np.ndarray) -> Rectification:
    """Rectification of a pair whose left-frame points map to the right frame by ``T_right_left``."""
    size = (left.width, left.height)
    R = np.ascontiguousarray(T_right_left[:3, :3], np.float64)
    t = np.ascontiguousarray(T_right_left[:3, 3], np.float64).reshape(3, 1)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(left.K, np.array(left.dist), right.K, np.array(right.dist), size,
                                                R, t, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    maps_l = cv2.initUndistortRectifyMap(left.K, np.array(left.dist), R1, P1, size, cv2.CV_32FC1)
    maps_r = cv2.initUndistortRectifyMap(right.K, np.array(right.dist), R2, P2, size, cv2.CV_32FC1)
    return Rectification(maps_l, maps_r, R1, Q, float(P1[0, 0]), float(np.linalg.norm(t)))


def disparity(rect: Rectification, rgb_left: np.ndarray, rgb_right: np.ndarray, expected_disp_px: float,
              search_px: int = 96, block: int = 7) -> np.ndarray:
    """``(H, W)`` float32 disparity of the rectified left image (NaN where unknown).

    The search is a band of ``search_px`` around the expected disparity: the
    pair's 15 cm baseline gives disparities of hundreds of pixels, and searching
    them all would be slow and ambiguous.
    """
    g_l = cv2.remap(cv2.cvtColor(rgb_left, cv2.COLOR_RGB2GRAY), *rect.maps_left, cv2.INTER_LINEAR)
    g_r = cv2.remap(cv2.cvtColor(rgb_right, cv2.COLOR_RGB2GRAY), *rect.maps_right, cv2.INTER_LINEAR)
    num = int(np.ceil(search_px / 16) * 16)
    min_d = int(max(0, expected_disp_px - num / 2))
    sgbm = cv2.StereoSGBM_create(minDisparity=min_d, numDisparities=num, blockSize=block,
                                 P1=8 * block * block, P2=32 * block * block, uniquenessRatio=5,
                                 speckleWindowSize=50, speckleRange=2, disp12MaxDiff=2,
                                 mode=cv2.STEREO_SGBM_MODE_SGBM)
    d = sgbm.compute(g_l, g_r).astype(np.float32) / 16.0
    d[d < min_d] = np.nan
    return d


def rectified_mask(rect: Rectification, mask_left: np.ndarray) -> np.ndarray:
    """A raw left-image mask in rectified left pixels (nearest neighbour)."""
    return cv2.remap(mask_left.astype(np.uint8), *rect.maps_left, cv2.INTER_NEAREST) > 0


def points_left(rect: Rectification, disp: np.ndarray, mask_rect: np.ndarray) -> np.ndarray:
    """``(N, 3)`` left-camera-frame points (metres) of the valid disparities inside ``mask_rect``."""
    v, u = np.nonzero(mask_rect & np.isfinite(disp))
    if len(u) == 0:
        return np.zeros((0, 3))
    hom = np.column_stack([u, v, disp[v, u], np.ones(len(u))]) @ rect.Q.T
    P_rect = hom[:, :3] / hom[:, 3:4]
    return P_rect @ rect.R1  # rectified → left camera frame (R1 maps left → rectified)


