"""Pose labels of seed 001 (§4.2): the part normal and the position coefficients.

Frames and units
----------------
* Camera frame: OpenCV (x right, y down, z forward), metres, as in
  :mod:`binpick.geometry.camera`. The thesis expresses both labels in the
  camera ("gripper") frame; here ``T_camera_part = T_base_camera⁻¹ · T_base_part``.
* Bounding box ``(x, y, w, h)`` in pixels, with the meaning of OpenCV's
  ``cv2.Rect`` (and of a detector's output): it covers pixel columns
  ``x … x+w-1`` and rows ``y … y+h-1``. With the pixel-centre convention of
  :mod:`binpick.geometry.camera` its edges are at ``u = x - 0.5``, ``u = x + w - 0.5``,
  ``v = y - 0.5`` and ``v = y + h - 0.5``; floats are allowed.
* Box frame (thesis Fig. 4.9): origin at the box's bottom-left corner
  ``(u, v) = (x - 0.5, y + h - 0.5)``, ``x_bo`` to the right and ``y_bo`` *up*
  (towards smaller ``v``), in pixels, so a point inside the box has
  ``0 ≤ x_bo ≤ w`` and ``0 ≤ y_bo ≤ h``.

Position coefficients (eq 4.8, 4.18): ``(k_d, x_bo, y_bo)`` with

* ``k_d = d · w_b`` (eq 4.19), ``d`` the part origin's depth, i.e. its camera
  z coordinate in metres (the pinhole ``d`` of eq 4.9–4.15; not the range
  ``‖p‖``), and ``w_b`` the box width in pixels of the full image the detector
  ran on (not normalised, not the width of the resized CNN patch): m·px.
* ``x_bo, y_bo`` (eq 4.20): the pixel where the part origin appears, in the box
  frame. Eq 4.20 measures image coordinates from the image centre (here the
  principal point); the offset of eq 4.16 cancels that origin, so only the
  pixel of the origin and the box corner matter.

Without distortion and with ``fx = fy = f``, :func:`position_from_coefficients`
is exactly eq 4.14 and 4.17. With distortion, the origin's pixel is where it
appears in the distorted image (what the detector and the CNN see) and the
inverse removes the distortion before scaling the ray to depth ``d``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays, project_points
from binpick.geometry.transforms import _as_shape, compose, invert_T, transform_points

__all__ = [
    "as_box", "box_center_px", "part_in_camera", "part_normal_in_camera", "position_coefficients",
    "position_from_coefficients",
]


def as_box(box: Sequence[float] | np.ndarray, name: str = "box") -> np.ndarray:
    """``box`` as a ``(4,)`` float64 ``(x, y, w, h)`` in pixels; ``ValueError`` unless ``w, h > 0``."""
    b = _as_shape(box, (4,), name)
    if not np.all(np.isfinite(b)) or b[2] <= 0 or b[3] <= 0:
        raise ValueError(f"{name} must be finite (x, y, w, h) pixels with w, h > 0, got {b.tolist()}")
    return b


def box_center_px(box: Sequence[float] | np.ndarray) -> np.ndarray:
    """``(2,)`` pixel ``(u, v)`` of the box's centre: ``(x - 0.5 + w/2, y - 0.5 + h/2)``."""
    x, y, w, h = as_box(box)
    return np.array([x - 0.5 + w / 2.0, y - 0.5 + h / 2.0])


def part_in_camera(T_base_camera: np.ndarray, T_base_part: np.ndarray) -> np.ndarray:
    """``(4, 4)`` ``T_camera_part = T_base_camera⁻¹ · T_base_part`` (both poses in the base frame, metres)."""
    return compose(invert_T(T_base_camera), T_base_part)


def part_normal_in_camera(
    T_base_camera: np.ndarray,
    T_base_part: np.ndarray,
    up_axis_part: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """The part's normal in the camera frame, eq 4.3–4.6 (the normal CNN's label).

    The points ``p_z = up`` and ``p_0 = 0`` of the part frame (eq 4.3, 4.4) are
    mapped into the camera frame (eq 4.5) and subtracted (eq 4.6), which is
    ``R_camera_part @ up``.

    Args:
        T_base_camera: ``(4, 4)`` camera pose in the base frame (OpenCV camera axes).
        T_base_part: ``(4, 4)`` part pose in the base frame.
        up_axis_part: ``(3,)`` the part's "up" axis (its rotation axis / grasp
            face normal) in the part frame; normalised here. The thesis's is +z.

    Returns:
        ``(3,)`` unit normal in the camera frame; ``(0, 0, -1)`` for a flat part
        under a camera that looks straight down.
    """
    up = _as_shape(up_axis_part, (3,), "up_axis_part")
    n = np.linalg.norm(up)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"up_axis_part must be a non-zero finite (3,) vector, got {up.tolist()}")
    p = transform_points(part_in_camera(T_base_camera, T_base_part), np.vstack([np.zeros(3), up / n]))
    return p[1] - p[0]


def position_coefficients(
    p_camera: Sequence[float] | np.ndarray,
    intr: CameraIntrinsics,
    box: Sequence[float] | np.ndarray,
    distort: bool = True,
) -> np.ndarray:
    """Position coefficients ``(k_d, x_bo, y_bo)`` of eq 4.19–4.20 (the position CNN's label).

    Args:
        p_camera: ``(3,)`` part origin in the camera frame, metres, ``z > 0``
            (e.g. ``part_in_camera(...)[:3, 3]``).
        intr: intrinsics of the image the box was detected in.
        box: ``(x, y, w, h)`` detection box in that image, pixels.
        distort: project with ``intr.dist`` (pixels of the real image); False
            gives the ideal pinhole pixel.

    Returns:
        ``(3,)`` float64: ``k_d = z · w`` in m·px, ``x_bo`` and ``y_bo`` in px
        (box frame: bottom-left origin, y up; see the module docstring).
    """
    p = _as_shape(p_camera, (3,), "p_camera")
    if not p[2] > 0:
        raise ValueError(f"the part origin must be in front of the camera (z > 0 m), got {p.tolist()}")
    x, y, w, h = as_box(box)
    u, v = project_points(p[None, :], intr, distort=distort)[0]
    return np.array([p[2] * w, u - (x - 0.5), (y + h - 0.5) - v])


def position_from_coefficients(
    coefficients: Sequence[float] | np.ndarray,
    intr: CameraIntrinsics,
    box: Sequence[float] | np.ndarray,
    undistort: bool = True,
) -> np.ndarray:
    """The part origin in the camera frame from (predicted) position coefficients, eq 4.14–4.17.

    ``d = k_d / w`` (eq 4.14); the origin's pixel is the box corner plus
    ``(x_bo, -y_bo)`` (eq 4.16); its viewing ray scaled to ``z = d`` (eq 4.17).

    Args:
        coefficients: ``(3,)`` ``(k_d, x_bo, y_bo)`` as :func:`position_coefficients` gives, ``k_d > 0``.
        intr: intrinsics of the image the box was detected in.
        box: ``(x, y, w, h)`` detection box, pixels.
        undistort: remove ``intr.dist`` (the inverse of ``distort=True``).

    Returns:
        ``(3,)`` part origin in the camera frame, metres.
    """
    k_d, x_bo, y_bo = _as_shape(coefficients, (3,), "coefficients")
    if not k_d > 0:
        raise ValueError(f"k_d must be positive (depth × box width, m·px), got {k_d}")
    x, y, w, h = as_box(box)
    uv = np.array([[x - 0.5 + x_bo, y + h - 0.5 - y_bo]])
    return pixels_to_rays(uv, intr, undistort=undistort)[0] * (k_d / w)
