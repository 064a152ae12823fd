"""Rigid-body transforms and rotations as small pure functions.

Conventions
-----------
* A transform ``T_a_b`` is a ``(4, 4)`` float64 homogeneous matrix that maps
  points expressed in frame ``b`` to frame ``a``: ``p_a = T_a_b @ p_b``.
* Rotations are ``(3, 3)`` float64 matrices; angles are in radians; lengths in
  metres.
* Quaternions are ``(4,)`` arrays in MuJoCo's ``(w, x, y, z)`` order.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "make_T", "invert_T", "compose", "transform_points", "rotation_about_axis", "quat_wxyz_from_R",
    "R_from_quat_wxyz", "rotation_angle_between", "R_align_z", "euler_zyz_to_R", "R_to_euler_zyz",
]

_EPS = 1e-12


def _as_shape(x: object, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """``x`` as a float64 array of ``shape`` (``None`` = any length), else ``ValueError``."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        dims = ["N" if s is None else str(s) for s in shape]
        want = f"({dims[0]},)" if len(dims) == 1 else "(" + ", ".join(dims) + ")"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    return a


def _check_T(T: object, name: str = "T") -> np.ndarray:
    T = _as_shape(T, (4, 4), name)
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=1e-9):
        raise ValueError(f"{name} must be homogeneous (last row [0, 0, 0, 1]), got {T[3]}")
    return T


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Homogeneous transform from a rotation and a translation.

    Args:
        R: ``(3, 3)`` rotation matrix (orientation of frame b in frame a).
        t: ``(3,)`` translation in metres (origin of frame b in frame a).

    Returns:
        ``(4, 4)`` transform ``T_a_b``.
    """
    T = np.eye(4)
    T[:3, :3] = _as_shape(R, (3, 3), "R")
    T[:3, 3] = _as_shape(t, (3,), "t")
    return T


def invert_T(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform: ``T_a_b -> T_b_a`` (uses ``R.T``, not a general inverse).

    Args:
        T: ``(4, 4)`` rigid transform.

    Returns:
        ``(4, 4)`` inverse transform.
    """
    T = _check_T(T)
    R_inv = T[:3, :3].T
    return make_T(R_inv, -R_inv @ T[:3, 3])


def compose(*Ts: np.ndarray) -> np.ndarray:
    """Left-to-right product ``Ts[0] @ Ts[1] @ ...``, e.g. ``compose(T_a_b, T_b_c) = T_a_c``.

    Args:
        *Ts: one or more ``(4, 4)`` transforms.

    Returns:
        ``(4, 4)`` composed transform.
    """
    if not Ts:
        raise ValueError("compose needs at least one (4, 4) transform")
    out = np.eye(4)
    for i, T in enumerate(Ts):
        out = out @ _check_T(T, f"Ts[{i}]")
    return out


def transform_points(T: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Apply ``T_a_b`` to points.

    Args:
        T: ``(4, 4)`` transform ``T_a_b``.
        P: ``(N, 3)`` points in frame b, metres.

    Returns:
        ``(N, 3)`` points in frame a, metres.
    """
    T = _check_T(T)
    P = _as_shape(P, (None, 3), "P")
    return P @ T[:3, :3].T + T[:3, 3]


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_about_axis(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation by ``angle_rad`` about ``axis`` (right-hand rule, Rodrigues' formula).

    Args:
        axis: ``(3,)`` non-zero axis (normalised here).
        angle_rad: rotation angle in radians.

    Returns:
        ``(3, 3)`` rotation matrix.
    """
    a = _as_shape(axis, (3,), "axis")
    n = np.linalg.norm(a)
    if n < _EPS:
        raise ValueError("axis must be a non-zero (3,) vector")
    K = _skew(a / n)
    return np.eye(3) + np.sin(angle_rad) * K + (1.0 - np.cos(angle_rad)) * (K @ K)


def quat_wxyz_from_R(R: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation matrix (Shepperd's method).

    Args:
        R: ``(3, 3)`` rotation matrix.

    Returns:
        ``(4,)`` quaternion ``(w, x, y, z)`` with ``w >= 0`` (the canonical sign).
    """
    R = _as_shape(R, (3, 3), "R")
    tr = np.trace(R)
    d = np.diag(R)
    i = int(np.argmax([tr, d[0], d[1], d[2]]))
    if i == 0:
        s = 2.0 * np.sqrt(max(1.0 + tr, 0.0))
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif i == 1:
        s = 2.0 * np.sqrt(max(1.0 + d[0] - d[1] - d[2], 0.0))
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif i == 2:
        s = 2.0 * np.sqrt(max(1.0 + d[1] - d[0] - d[2], 0.0))
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(max(1.0 + d[2] - d[0] - d[1], 0.0))
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def R_from_quat_wxyz(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion.

    Args:
        q: ``(4,)`` quaternion ``(w, x, y, z)``; normalised here, must be non-zero.

    Returns:
        ``(3, 3)`` rotation matrix.
    """
    q = _as_shape(q, (4,), "q")
    n = np.linalg.norm(q)
    if n < _EPS:
        raise ValueError("q must be a non-zero (4,) quaternion (w, x, y, z)")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_angle_between(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle between two rotations, i.e. the angle of ``R_a.T @ R_b``.

    Args:
        R_a: ``(3, 3)`` rotation matrix.
        R_b: ``(3, 3)`` rotation matrix.

    Returns:
        Angle in radians, in ``[0, pi]`` (accurate also for tiny angles).
    """
    R = _as_shape(R_a, (3, 3), "R_a").T @ _as_shape(R_b, (3, 3), "R_b")
    c = (np.trace(R) - 1.0) / 2.0
    s = np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return float(np.arctan2(s, c))


def R_align_z(z_axis: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """A rotation whose third column is ``z_axis``, with a yaw about it.

    The x axis (at zero yaw) is world x projected onto the plane orthogonal to
    ``z_axis``; when ``z_axis`` is within ~8 degrees of ±world x (``|z·x| > 0.99``)
    world y is projected instead. So ``z = ±world z`` is well defined: ``z = -e_z``
    (looking straight down) gives ``diag(1, -1, -1)``, and ``z = +e_z`` gives the
    identity. The y axis completes a right-handed frame, ``y = z × x``; then the
    frame is rotated by ``yaw_rad`` about its own z: ``R = R0 @ Rz(yaw_rad)``.

    Args:
        z_axis: ``(3,)`` direction of the new z axis (normalised here, non-zero).
        yaw_rad: rotation about the new z axis in radians.

    Returns:
        ``(3, 3)`` rotation matrix (columns are the new axes in the old frame).
    """
    z = _as_shape(z_axis, (3,), "z_axis")
    n = np.linalg.norm(z)
    if n < _EPS:
        raise ValueError("z_axis must be a non-zero (3,) vector")
    z = z / n
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) <= 0.99 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R0 = np.column_stack([x, y, z])
    return R0 @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), yaw_rad)


def _Rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _Ry(b: float) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def euler_zyz_to_R(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Rotation from intrinsic Z-Y-Z Euler angles: ``R = Rz(alpha) @ Ry(beta) @ Rz(gamma)``.

    Intrinsic: rotate by ``alpha`` about z, then by ``beta`` about the new y,
    then by ``gamma`` about the newest z (scipy's ``from_euler('ZYZ', ...)``).
    Explicitly (c = cos, s = sin)::

        [[cα cβ cγ − sα sγ,  −cα cβ sγ − sα cγ,  cα sβ],
         [sα cβ cγ + cα sγ,  −sα cβ sγ + cα cγ,  sα sβ],
         [−sβ cγ,             sβ sγ,              cβ  ]]

    Args:
        alpha, beta, gamma: angles in radians.

    Returns:
        ``(3, 3)`` rotation matrix.
    """
    return _Rz(alpha) @ _Ry(beta) @ _Rz(gamma)


def R_to_euler_zyz(R: np.ndarray) -> tuple[float, float, float]:
    """Intrinsic Z-Y-Z Euler angles of a rotation (inverse of :func:`euler_zyz_to_R`).

    Args:
        R: ``(3, 3)`` rotation matrix.

    Returns:
        ``(alpha, beta, gamma)`` in radians with ``beta`` in ``[0, pi]`` and
        ``alpha, gamma`` in ``(-pi, pi]``. At the singularities (``sin beta ≈ 0``)
        only ``alpha ± gamma`` is defined; ``gamma = 0`` is returned there.
    """
    R = _as_shape(R, (3, 3), "R")
    sb = np.hypot(R[0, 2], R[1, 2])
    beta = float(np.arctan2(sb, R[2, 2]))
    if sb > 1e-9:
        alpha = float(np.arctan2(R[1, 2], R[0, 2]))
        gamma = float(np.arctan2(R[2, 1], -R[2, 0]))
    elif R[2, 2] > 0:  # beta ≈ 0: R ≈ Rz(alpha + gamma)
        alpha, gamma = float(np.arctan2(R[1, 0], R[0, 0])), 0.0
    else:  # beta ≈ pi: upper-left block ≈ [[-c, -s], [-s, c]] with angle alpha - gamma
        alpha, gamma = float(np.arctan2(-R[1, 0], -R[0, 0])), 0.0
    return alpha, beta, gamma


# A tool frame whose +z (approach axis) points straight down, x along the base x axis.
R_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
R_TOOL_DOWN.setflags(write=False)
