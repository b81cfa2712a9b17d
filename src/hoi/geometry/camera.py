"""Pinhole cameras: intrinsics, projection, and the extrinsics <-> camera-centre conversions of docs/conventions.md."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import torch

from hoi.geometry._checks import as_tensor, check_finite, check_last_dims


@dataclass(frozen=True)
class Intrinsics:
    """Pixel focal lengths and principal point of a pinhole camera, with the image size.

    Pixel centres are at integer + 0.5 (pixel ``(row i, col j)`` is sampled at ``u = j + 0.5, v = i + 0.5``).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self):
        for name in ("fx", "fy", "cx", "cy"):
            v = float(getattr(self, name))
            if v != v or v in (float("inf"), float("-inf")):
                raise ValueError(f"Intrinsics.{name} must be finite, got {v}")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")

    @classmethod
    def from_fov(cls, fov_deg: float, width: int, height: int) -> Intrinsics:
        """Square pixels with a horizontal field of view ``fov_deg``; principal point at the image centre."""
        import math

        f = 0.5 * width / math.tan(math.radians(fov_deg) / 2)
        return cls(f, f, width / 2, height / 2, int(width), int(height))

    def as_tensor(self, dtype=torch.float32) -> torch.Tensor:
        """``(4,)`` tensor ``(fx, fy, cx, cy)``."""
        return torch.tensor([self.fx, self.fy, self.cx, self.cy], dtype=dtype)


def annotation_intrinsics(width: int, height: int, fov_deg: float, camera: Mapping | None = None) -> np.ndarray:
    """``(4,)`` ``(fx, fy, cx, cy)``, the annotation camera of a ``width x height`` frame (the camera the body and
    the object poses are solved in): the video's own ``camera`` where its manifest gives one
    (:attr:`hoi.tables.manifest.VideoEntry.camera`: ``{"fx", "fy", "cx", "cy"}`` pixels as they are, or
    ``{"fov_deg"}``), else square pixels with the horizontal field of view ``fov_deg`` (the config's), centred.

    Raises:
        ValueError: a ``camera`` with other keys, or values that are not finite and positive (a field of view
            outside (0, 180) degrees).
    """
    if camera is not None:
        keys = set(camera)
        if keys == {"fx", "fy", "cx", "cy"}:
            K = np.array([float(camera[k]) for k in ("fx", "fy", "cx", "cy")])
            if not (np.isfinite(K).all() and (K > 0).all()):
                raise ValueError(f"annotation camera: fx, fy, cx, cy must be finite and positive, got {K.tolist()}")
            return K
        if keys != {"fov_deg"}:
            raise ValueError(f"annotation camera: expected fx, fy, cx, cy or fov_deg, got {sorted(keys)}")
        fov_deg = camera["fov_deg"]
    fov = float(fov_deg)
    if not 0 < fov < 180:
        raise ValueError(f"annotation camera: the field of view must be between 0 and 180 degrees, got {fov_deg}")
    f = 0.5 * width / math.tan(math.radians(fov) / 2)
    return np.array([f, f, width / 2, height / 2])


def _intrinsics_tensor(K, like: torch.Tensor) -> torch.Tensor:
    if isinstance(K, Intrinsics):
        K = K.as_tensor(like.dtype)
    K = as_tensor(K, "K").to(dtype=like.dtype, device=like.device)
    check_last_dims(K, (4,), "intrinsics (fx, fy, cx, cy)")
    return K


def transform_points(points, R, T) -> torch.Tensor:
    """Rigid transform ``X' = R @ X + T``.

    Args:
        points: ``(..., N, 3)``; R: ``(..., 3, 3)``; T: ``(..., 3)`` (batch dims broadcast).
    Returns:
        ``(..., N, 3)``.
    """
    X, R, T = as_tensor(points, "points"), as_tensor(R, "R"), as_tensor(T, "T")
    check_last_dims(X, (3,), "points")
    check_last_dims(R, (3, 3), "R")
    check_last_dims(T, (3,), "T")
    return X @ R.transpose(-1, -2) + T[..., None, :]


def project(points_cam, K) -> torch.Tensor:
    """Perspective projection of camera-frame points to pixels.

    Args:
        points_cam: ``(..., N, 3)`` points in the camera frame (z forward, must be > 0 to be visible).
        K: :class:`Intrinsics` or ``(..., 4)`` tensor ``(fx, fy, cx, cy)``.
    Returns:
        ``(..., N, 2)`` pixel coordinates ``(u, v)``. Depths are clamped at 1e-6 to avoid division by 0.
    """
    X = as_tensor(points_cam, "points_cam")
    check_last_dims(X, (3,), "points_cam")
    K = _intrinsics_tensor(K, X)
    z = X[..., 2:3].clamp_min(1e-6)
    f, c = K[..., None, 0:2], K[..., None, 2:4]
    return X[..., :2] / z * f + c


def unproject(uv, depth, K) -> torch.Tensor:
    """Inverse of :func:`project`: ``(..., N, 2)`` pixels and ``(..., N)`` depths -> ``(..., N, 3)`` camera points."""
    uv, depth = as_tensor(uv, "uv"), as_tensor(depth, "depth")
    check_last_dims(uv, (2,), "uv")
    K = _intrinsics_tensor(K, uv)
    xy = (uv - K[..., None, 2:4]) / K[..., None, 0:2]
    return torch.cat([xy * depth[..., None], depth[..., None]], -1)


def camera_centre(cam_R, cam_T) -> torch.Tensor:
    """Camera centre in the body frame: ``t_cam = -cam_R^T @ cam_T``; ``(..., 3, 3), (..., 3) -> (..., 3)``."""
    R, T = as_tensor(cam_R, "cam_R"), as_tensor(cam_T, "cam_T")
    check_last_dims(R, (3, 3), "cam_R")
    check_last_dims(T, (3,), "cam_T")
    check_finite(R, "cam_R")
    check_finite(T, "cam_T")
    return -(R.transpose(-1, -2) @ T[..., None])[..., 0]


def cam_T_from_centre(cam_R, t_cam) -> torch.Tensor:
    """Inverse of :func:`camera_centre`: ``cam_T = -cam_R @ t_cam``; ``(..., 3, 3), (..., 3) -> (..., 3)``."""
    R, t = as_tensor(cam_R, "cam_R"), as_tensor(t_cam, "t_cam")
    check_last_dims(R, (3, 3), "cam_R")
    check_last_dims(t, (3,), "t_cam")
    return -(R @ t[..., None])[..., 0]


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> torch.Tensor:
    """World-to-camera rotation ``cam_R`` (OpenCV axes) for a camera at ``eye`` looking at ``target``.

    Args:
        eye, target: ``(..., 3)``; up: ``(3,)`` or ``(..., 3)`` world up direction (image up = -y_cam).
    Returns:
        ``(..., 3, 3)`` rotation whose rows are the camera axes (x right, y down, z forward) in world coordinates.
    """
    eye, target = as_tensor(eye, "eye"), as_tensor(target, "target")
    up = as_tensor(up, "up").to(eye.dtype).expand_as(eye)
    z = torch.nn.functional.normalize(target - eye, dim=-1)
    x = torch.linalg.cross(z, up, dim=-1)
    degenerate = torch.linalg.norm(x, dim=-1, keepdim=True) < 1e-8
    alt = torch.tensor([0.0, 0.0, 1.0], dtype=eye.dtype).expand_as(eye)
    x = torch.where(degenerate, torch.linalg.cross(z, alt, dim=-1), x)
    x = torch.nn.functional.normalize(x, dim=-1)
    y = torch.linalg.cross(z, x, dim=-1)
    return torch.stack([x, y, z], -2)
