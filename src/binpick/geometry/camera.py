"""Pinhole camera with OpenCV (Brown–Conrady) lens distortion.

Conventions
-----------
* Camera frame: OpenCV — x right, y down, z forward (optical axis); metres.
* Pixels: OpenCV — ``(u, v) = (column, row)``, pixel centres at integer
  coordinates, the top-left pixel's centre is ``(0, 0)``.
* Normalized coordinates: ``(x, y) = (X / Z, Y / Z)``, dimensionless.
* Distortion: OpenCV order ``(k1, k2, p1, p2, k3)``; it maps undistorted
  normalized coordinates to distorted ones, exactly like ``cv2.projectPoints``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from binpick.geometry.transforms import _as_shape, _check_T

__all__ = [
    "CameraIntrinsics", "distort_normalized", "undistort_normalized", "project_points",
    "pixels_to_rays", "backproject", "undistort_pixels", "intersect_ray_plane", "pixel_to_plane", "crop_intrinsics",
    "strided_intrinsics",
]

Dist5 = tuple[float, float, float, float, float]
_ZERO_DIST: Dist5 = (0.0, 0.0, 0.0, 0.0, 0.0)


def _check_dist(dist: Sequence[float], name: str = "dist") -> Dist5:
    d = np.asarray(dist, dtype=np.float64).ravel()
    if d.shape != (5,) or not np.all(np.isfinite(d)):
        raise ValueError(f"{name} must be 5 finite values (k1, k2, p1, p2, k3), got {list(d)}")
    return tuple(float(v) for v in d)  # type: ignore[return-value]


MAX_SIDE_PX = 65536  # no camera delivers more pixels a side


@dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of a pinhole camera with OpenCV distortion.

    Attributes:
        width, height: image size in pixels.
        fx, fy: focal lengths in pixels.
        cx, cy: principal point in pixels (OpenCV convention, centres at integers).
        dist: ``(k1, k2, p1, p2, k3)`` in OpenCV order.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: Dist5 = _ZERO_DIST

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer() or not 0 < int(v) <= MAX_SIDE_PX:
                raise ValueError(f"{name} must be a whole number of pixels in 1..{MAX_SIDE_PX}, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("fx", "fy", "cx", "cy"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"fx and fy must be positive (pixels), got fx={self.fx}, fy={self.fy}")
        object.__setattr__(self, "dist", _check_dist(self.dist))

    @property
    def K(self) -> np.ndarray:
        """``(3, 3)`` camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def has_distortion(self) -> bool:
        """True when any distortion coefficient is non-zero."""
        return any(v != 0.0 for v in self.dist)

    @classmethod
    def from_fovy(
        cls, width: int, height: int, fovy_rad: float, dist: Sequence[float] = _ZERO_DIST
    ) -> CameraIntrinsics:
        """Square-pixel pinhole of an OpenGL/MuJoCo render, in OpenCV pixel convention.

        ``fx = fy = (height / 2) / tan(fovy / 2)``, ``cx = (width - 1) / 2``,
        ``cy = (height - 1) / 2``.

        Args:
            width, height: image size in pixels.
            fovy_rad: full vertical field of view in radians, in ``(0, pi)``.
            dist: ``(k1, k2, p1, p2, k3)``.
        """
        if not 0.0 < fovy_rad < math.pi:
            raise ValueError(f"fovy_rad must be in (0, pi) radians, got {fovy_rad}")
        f = (height / 2.0) / math.tan(fovy_rad / 2.0)
        cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
        return cls(width, height, f, f, cx, cy, _check_dist(dist))

    def to_dict(self) -> dict[str, Any]:
        """``{"K": 3x3 nested list, "dist": [k1, k2, p1, p2, k3], "width": int, "height": int}``."""
        return {"K": self.K.tolist(), "dist": list(self.dist), "width": self.width, "height": self.height}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CameraIntrinsics:
        """Inverse of :meth:`to_dict`.

        ``dist`` may be missing (no distortion), have 4 values (``k3 = 0``), or
        OpenCV's longer forms when the extra coefficients are all zero.
        """
        missing = [k for k in ("K", "width", "height") if k not in d]
        if missing:
            raise ValueError(f"camera intrinsics dict lacks {missing}; needs K, width, height[, dist]")
        K = _as_shape(d["K"], (3, 3), "K")
        if K[0, 1] != 0.0 or K[1, 0] != 0.0 or not np.allclose(K[2], (0.0, 0.0, 1.0)):
            raise ValueError(f"K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {K.tolist()}")
        dist = np.asarray(d.get("dist", _ZERO_DIST), dtype=np.float64).ravel()
        if dist.size == 4:
            dist = np.append(dist, 0.0)
        elif dist.size > 5 and np.all(dist[5:] == 0.0):
            dist = dist[:5]
        return cls(d["width"], d["height"], K[0, 0], K[1, 1], K[0, 2], K[1, 2], _check_dist(dist))

    def without_distortion(self) -> CameraIntrinsics:
        """The same camera with all distortion coefficients zero."""
        return dataclasses.replace(self, dist=_ZERO_DIST)


def distort_normalized(xy: np.ndarray, dist: Sequence[float]) -> np.ndarray:
    """Apply OpenCV's radial + tangential distortion to normalized coordinates.

    ``r² = x² + y²``, ``radial = 1 + k1 r² + k2 r⁴ + k3 r⁶``,
    ``x_d = x·radial + 2 p1 x y + p2 (r² + 2x²)``,
    ``y_d = y·radial + p1 (r² + 2y²) + 2 p2 x y``.

    Args:
        xy: ``(N, 2)`` undistorted normalized coordinates.
        dist: ``(k1, k2, p1, p2, k3)``.

    Returns:
        ``(N, 2)`` distorted normalized coordinates.
    """
    xy = _as_shape(xy, (None, 2), "xy")
    k1, k2, p1, p2, k3 = _check_dist(dist)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.column_stack([xd, yd])


def undistort_normalized(xy_d: np.ndarray, dist: Sequence[float], iterations: int = 20) -> np.ndarray:
    """Invert :func:`distort_normalized` by Newton's method (analytic 2×2 Jacobian).

    Starts at ``xy_d`` and stops early once every step is below 1e-15. Converges
    to < 1e-12 within an image for ordinary lenses (|k1| ≤ 0.4). Where the model
    is not invertible (it folds back, far outside a real image) the result is
    meaningless; check with ``distort_normalized`` if that can happen.

    Args:
        xy_d: ``(N, 2)`` distorted normalized coordinates.
        dist: ``(k1, k2, p1, p2, k3)``.
        iterations: maximum Newton iterations.

    Returns:
        ``(N, 2)`` undistorted normalized coordinates.
    """
    xy_d = _as_shape(xy_d, (None, 2), "xy_d")
    k1, k2, p1, p2, k3 = _check_dist(dist)
    xy = xy_d.copy()
    if not any((k1, k2, p1, p2, k3)):
        return xy
    for _ in range(iterations):
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r²
        fx = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xy_d[:, 0]
        fy = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - xy_d[:, 1]
        j00 = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
        j01 = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y  # the Jacobian is symmetric
        j11 = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
        det = j00 * j11 - j01 * j01
        ok = np.abs(det) > 1e-12
        safe = np.where(ok, det, 1.0)
        dx = np.where(ok, (j11 * fx - j01 * fy) / safe, 0.0)
        dy = np.where(ok, (j00 * fy - j01 * fx) / safe, 0.0)
        xy[:, 0] -= dx
        xy[:, 1] -= dy
        if xy.shape[0] == 0 or max(np.max(np.abs(dx)), np.max(np.abs(dy))) < 1e-15:
            break
    return xy


def project_points(P_camera: np.ndarray, intr: CameraIntrinsics, distort: bool = True) -> np.ndarray:
    """Project camera-frame points to pixels (as ``cv2.projectPoints`` with zero pose).

    Args:
        P_camera: ``(N, 3)`` points in the camera frame, metres.
        intr: camera intrinsics.
        distort: apply ``intr.dist``; False gives the ideal pinhole pixel.

    Returns:
        ``(N, 2)`` pixels ``(u, v)``; NaN for points with ``z <= 0`` (behind the camera).
    """
    P = _as_shape(P_camera, (None, 3), "P_camera")
    z = P[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = P[:, :2] / np.where(z > 0, z, np.nan)[:, None]
    if distort:
        xy = distort_normalized(xy, intr.dist)
    return np.column_stack([intr.fx * xy[:, 0] + intr.cx, intr.fy * xy[:, 1] + intr.cy])


def pixels_to_rays(uv: np.ndarray, intr: CameraIntrinsics, undistort: bool = True) -> np.ndarray:
    """Viewing rays of pixels, scaled to unit z.

    Args:
        uv: ``(N, 2)`` pixels ``(u, v)``.
        intr: camera intrinsics.
        undistort: remove ``intr.dist`` (pixels of the real, distorted image);
            False treats ``uv`` as ideal pinhole pixels.

    Returns:
        ``(N, 3)`` camera-frame directions ``(x, y, 1)``.
    """
    uv = _as_shape(uv, (None, 2), "uv")
    xy = np.column_stack([(uv[:, 0] - intr.cx) / intr.fx, (uv[:, 1] - intr.cy) / intr.fy])
    if undistort:
        xy = undistort_normalized(xy, intr.dist)
    return np.column_stack([xy, np.ones(len(xy))])


def backproject(
    uv: np.ndarray, depth_m: np.ndarray, intr: CameraIntrinsics, undistort: bool = True
) -> np.ndarray:
    """Camera-frame points of pixels with planar depth (the z coordinate, as a depth camera gives).

    Args:
        uv: ``(N, 2)`` pixels ``(u, v)``.
        depth_m: ``(N,)`` depth (camera z) in metres.
        intr: camera intrinsics.
        undistort: as in :func:`pixels_to_rays`.

    Returns:
        ``(N, 3)`` points in the camera frame, metres.
    """
    uv = _as_shape(uv, (None, 2), "uv")
    return pixels_to_rays(uv, intr, undistort) * _as_shape(depth_m, (uv.shape[0],), "depth_m")[:, None]


def undistort_pixels(uv: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """Ideal (undistorted) pixels, with the same ``K``, of distorted image pixels.

    Args:
        uv: ``(N, 2)`` pixels of the distorted image.
        intr: camera intrinsics.

    Returns:
        ``(N, 2)`` pixels where an ideal pinhole with ``intr.K`` sees the same rays.
    """
    xy = pixels_to_rays(uv, intr, undistort=True)
    return np.column_stack([intr.fx * xy[:, 0] + intr.cx, intr.fy * xy[:, 1] + intr.cy])


def intersect_ray_plane(
    origin: np.ndarray, direction: np.ndarray, plane_point: np.ndarray, plane_normal: np.ndarray
) -> np.ndarray | None:
    """Intersection of the ray ``origin + t·direction`` (``t >= 0``) with a plane.

    Args:
        origin: ``(3,)`` ray origin.
        direction: ``(3,)`` non-zero ray direction (any length).
        plane_point: ``(3,)`` a point on the plane.
        plane_normal: ``(3,)`` non-zero plane normal (any length, either sign).

    Returns:
        ``(3,)`` intersection point, or None when the ray is parallel to the plane
        or the plane is behind the origin. All in the same frame and units.
    """
    o = _as_shape(origin, (3,), "origin")
    d = _as_shape(direction, (3,), "direction")
    p0 = _as_shape(plane_point, (3,), "plane_point")
    n = _as_shape(plane_normal, (3,), "plane_normal")
    nd, nn = np.linalg.norm(d), np.linalg.norm(n)
    if nd == 0.0 or nn == 0.0:
        raise ValueError("direction and plane_normal must be non-zero (3,) vectors")
    denom = float(n @ d)
    if abs(denom) <= 1e-12 * nd * nn:
        return None
    t = float(n @ (p0 - o)) / denom
    if t < 0.0:
        return None
    return o + t * d


def pixel_to_plane(
    uv: np.ndarray,
    intr: CameraIntrinsics,
    T_world_camera: np.ndarray,
    plane_point_world: np.ndarray,
    plane_normal_world: np.ndarray,
) -> np.ndarray | None:
    """World point where a (distorted-image) pixel's ray meets a world plane.

    Args:
        uv: ``(2,)`` pixel ``(u, v)``.
        intr: camera intrinsics (distortion is removed).
        T_world_camera: ``(4, 4)`` camera pose in the world.
        plane_point_world: ``(3,)`` a point on the plane, world frame, metres.
        plane_normal_world: ``(3,)`` plane normal, world frame.

    Returns:
        ``(3,)`` world point in metres, or None when parallel or behind the camera.
    """
    uv = _as_shape(uv, (2,), "uv")
    T = _check_T(T_world_camera, "T_world_camera")
    ray_c = pixels_to_rays(uv[None, :], intr)[0]
    return intersect_ray_plane(T[:3, 3], T[:3, :3] @ ray_c, plane_point_world, plane_normal_world)


def crop_intrinsics(intr: CameraIntrinsics, box_px: tuple[int, int, int, int]) -> CameraIntrinsics:
    """The intrinsics of the window ``box_px`` = ``(row0, row1, col0, col1)`` (half-open) of ``intr``'s
    image: the same focal lengths and distortion, the principal point moved by the window's origin
    (pixels), so every window pixel keeps its ray."""
    r0, r1, c0, c1 = (int(v) for v in box_px)
    if not (0 <= r0 < r1 <= intr.height and 0 <= c0 < c1 <= intr.width):
        raise ValueError(f"window rows {r0}..{r1}, columns {c0}..{c1} is not inside the "
                          f"{intr.width}×{intr.height} image")
    return dataclasses.replace(intr, width=c1 - c0, height=r1 - r0, cx=intr.cx - c0, cy=intr.cy - r0)


def strided_intrinsics(intr: CameraIntrinsics, stride_px: int) -> CameraIntrinsics:
    """The intrinsics of ``image[::stride_px, ::stride_px]``: its pixel ``(u, v)`` is the full image's
    ``(stride·u, stride·v)``, so the focal lengths and the principal point divide by the stride and
    every kept pixel keeps its ray (pixels)."""
    s = int(stride_px)
    if s < 1:
        raise ValueError(f"stride_px must be a positive integer, got {stride_px!r}")
    if s == 1:
        return intr
    return dataclasses.replace(intr, width=-(-intr.width // s), height=-(-intr.height // s), fx=intr.fx / s,
                               fy=intr.fy / s, cx=intr.cx / s, cy=intr.cy / s)
