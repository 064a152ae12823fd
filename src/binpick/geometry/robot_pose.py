"""Poses as robot controllers write them: millimetres, and the rotation in the controller's convention.

Inside binpick a pose is a 4×4 transform in metres (:mod:`binpick.geometry.transforms`); at the edge to a
robot program it becomes six or seven numbers:

* ``axis_angle`` (Universal Robots' ``p[x, y, z, rx, ry, rz]``): the rotation vector, radians;
* ``quaternion`` (ABB RAPID's ``[q1, q2, q3, q4]``): ``w, x, y, z``, unit, ``w >= 0``;
* ``euler_zyx`` (KUKA's ``A, B, C``): rotations about z, then the new y, then the new x, degrees
  (``R = Rz(A) @ Ry(B) @ Rx(C)``).

Positions are always millimetres.
"""

from __future__ import annotations

import numpy as np

from binpick.errors import UnknownNameError
from binpick.geometry.transforms import R_from_quat_wxyz, make_T, quat_wxyz_from_R, rotation_about_axis

__all__ = ["ROTATION_CONVENTIONS", "robot_pose_from_T", "T_from_robot_pose", "rotvec_from_R", "R_from_rotvec",
           "euler_zyx_deg_from_R", "R_from_euler_zyx_deg"]

ROTATION_CONVENTIONS: dict[str, int] = {"axis_angle": 3, "quaternion": 4, "euler_zyx": 3}
"""Convention name → how many numbers its rotation takes."""


def rotvec_from_R(R: np.ndarray) -> np.ndarray:
    """``(3,)`` rotation vector (axis × angle, radians, angle in [0, π]) of a ``(3, 3)`` rotation matrix."""
    q = quat_wxyz_from_R(np.asarray(R, float))
    w, v = float(q[0]), np.asarray(q[1:], float)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(s, w)
    if angle > np.pi:  # the shorter way round
        angle -= 2.0 * np.pi
    return v / s * angle


def R_from_rotvec(rv: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation matrix of a ``(3,)`` rotation vector (radians)."""
    rv = np.asarray(rv, float).reshape(3)
    angle = float(np.linalg.norm(rv))
    if angle < 1e-12:
        return np.eye(3)
    return rotation_about_axis(rv / angle, angle)


def euler_zyx_deg_from_R(R: np.ndarray) -> np.ndarray:
    """``(3,)`` ``A, B, C`` degrees with ``R = Rz(A) Ry(B) Rx(C)``; at gimbal lock (B = ±90°) C is 0."""
    R = np.asarray(R, float)
    sb = -float(np.clip(R[2, 0], -1.0, 1.0))
    b = np.arcsin(sb)
    if abs(sb) < 1.0 - 1e-9:
        a = np.arctan2(R[1, 0], R[0, 0])
        c = np.arctan2(R[2, 1], R[2, 2])
    else:
        a = np.arctan2(-R[0, 1], R[1, 1])
        c = 0.0
    return np.degrees([a, b, c])


def R_from_euler_zyx_deg(abc_deg: np.ndarray) -> np.ndarray:
    """``(3, 3)`` ``Rz(A) Ry(B) Rx(C)`` of ``A, B, C`` in degrees."""
    a, b, c = np.radians(np.asarray(abc_deg, float).reshape(3))
    z, y, x = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    return rotation_about_axis(z, a) @ rotation_about_axis(y, b) @ rotation_about_axis(x, c)


def _check(convention: str) -> None:
    if convention not in ROTATION_CONVENTIONS:
        raise UnknownNameError("rotation convention", convention, ROTATION_CONVENTIONS)


def robot_pose_from_T(T_base_tool: np.ndarray, convention: str = "axis_angle") -> np.ndarray:
    """``(6,)`` or ``(7,)``: position in millimetres, then the rotation in ``convention`` (module docstring)."""
    _check(convention)
    T = np.asarray(T_base_tool, float)
    R = T[:3, :3]
    if convention == "axis_angle":
        rot = rotvec_from_R(R)
    elif convention == "quaternion":
        rot = quat_wxyz_from_R(R)
        rot = -rot if rot[0] < 0 else rot
    else:
        rot = euler_zyx_deg_from_R(R)
    return np.r_[1e3 * T[:3, 3], rot]


def T_from_robot_pose(values: np.ndarray, convention: str = "axis_angle") -> np.ndarray:
    """The ``(4, 4)`` transform (metres) of a robot pose in ``convention``; raises ValueError for the wrong
    count of numbers or a non-finite one."""
    _check(convention)
    v = np.asarray(values, float).ravel()
    n = 3 + ROTATION_CONVENTIONS[convention]
    if v.size != n or not np.all(np.isfinite(v)):
        raise ValueError(f"a {convention} pose is {n} finite numbers (x y z in mm, then the rotation), got {v.size}")
    rot = v[3:]
    if convention == "axis_angle":
        R = R_from_rotvec(rot)
    elif convention == "quaternion":
        norm = float(np.linalg.norm(rot))
        if norm < 1e-9:
            raise ValueError("a quaternion of length 0 is no rotation")
        R = R_from_quat_wxyz(rot / norm)
    else:
        R = R_from_euler_zyx_deg(rot)
    return make_T(R, 1e-3 * v[:3])
