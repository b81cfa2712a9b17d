"""Geometry: rotations, cameras, the 2.5D ray representation and ray-to-ray distances.

Conventions (see docs/conventions.md): metres and radians; the body frame maps to the camera with
``X_cam = cam_R @ X + cam_T``; the camera centre in the body frame is ``t_cam = -cam_R.T @ cam_T``;
pixels follow OpenCV (``u = fx * X / Z + cx``, ``v = fy * Y / Z + cy``).
"""

from hoi.geometry.camera import (
    Intrinsics,
    cam_T_from_centre,
    camera_centre,
    look_at,
    project,
    transform_points,
    unproject,
)
from hoi.geometry.rays import (
    pairwise_ray_distance,
    pixels_to_25d,
    points_to_25d,
    ray_distance,
    rays_point_distance,
)
from hoi.geometry.rotations import (
    axis_angle_to_matrix,
    geodesic_angle,
    matrix_to_axis_angle,
    matrix_to_rot6d,
    rot6d_to_matrix,
)

__all__ = [
    "Intrinsics",
    "axis_angle_to_matrix",
    "cam_T_from_centre",
    "camera_centre",
    "geodesic_angle",
    "look_at",
    "matrix_to_axis_angle",
    "matrix_to_rot6d",
    "pairwise_ray_distance",
    "pixels_to_25d",
    "points_to_25d",
    "project",
    "ray_distance",
    "rays_point_distance",
    "rot6d_to_matrix",
    "transform_points",
    "unproject",
]
