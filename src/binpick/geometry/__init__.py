"""Pure camera and rigid-body maths (numpy; metres, radians, OpenCV camera frame)."""

from binpick.geometry.camera import (
    CameraIntrinsics,
    backproject,
    distort_normalized,
    intersect_ray_plane,
    pixel_to_plane,
    pixels_to_rays,
    project_points,
    undistort_normalized,
    undistort_pixels,
)
from binpick.geometry.transforms import (
    R_align_z,
    R_from_quat_wxyz,
    R_to_euler_zyz,
    compose,
    euler_zyz_to_R,
    invert_T,
    make_T,
    quat_wxyz_from_R,
    rotation_about_axis,
    rotation_angle_between,
    transform_points,
)

__all__ = [
    "CameraIntrinsics", "backproject", "distort_normalized", "intersect_ray_plane", "pixel_to_plane",
    "pixels_to_rays", "project_points", "undistort_normalized", "undistort_pixels",
    "R_align_z", "R_from_quat_wxyz", "R_to_euler_zyz", "compose", "euler_zyz_to_R", "invert_T",
    "make_T", "quat_wxyz_from_R", "rotation_about_axis", "rotation_angle_between", "transform_points",
]
