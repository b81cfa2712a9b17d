"""The 2.5D representation (paper eq. 6-7) and the ray-to-ray distance (eq. 11) used to group images.

A 2.5D item is ``X_2.5D = [d_1 .. d_n, t_cam]`` of shape ``(n + 1, 3)``: unit ray directions in the body frame
from the camera centre ``t_cam`` through each keypoint. Two items are close when their rays nearly intersect.
"""

from __future__ import annotations

import torch

from hoi.geometry._checks import as_tensor, check_finite, check_last_dims
from hoi.geometry.camera import _intrinsics_tensor, camera_centre

#: ``|d x d'|`` below this is treated as parallel lines (distance from a point of one line to the other).
PARALLEL_EPS = 1e-6


def pixels_to_25d(uv, K, cam_R, cam_T) -> torch.Tensor:
    """2.5D from 2D keypoints and the camera (eq. 6-7 left side).

    ``x = ((u - cx) / fx, (v - cy) / fy, 1)``, ``d = normalize(cam_R^T @ x)``, ``t_cam = -cam_R^T @ cam_T``.

    Args:
        uv: ``(..., n, 2)`` pixel coordinates.
        K: :class:`~hoi.geometry.Intrinsics` or ``(..., 4)`` ``(fx, fy, cx, cy)``.
        cam_R: ``(..., 3, 3)`` body-to-camera rotation; cam_T: ``(..., 3)``.
    Returns:
        ``(..., n + 1, 3)``.
    """
    uv = as_tensor(uv, "uv")
    check_last_dims(uv, (2,), "uv")
    check_finite(uv, "uv")
    R = as_tensor(cam_R, "cam_R").to(uv.dtype)
    T = as_tensor(cam_T, "cam_T").to(uv.dtype)
    K = _intrinsics_tensor(K, uv)
    xy = (uv - K[..., None, 2:4]) / K[..., None, 0:2]
    x = torch.cat([xy, torch.ones_like(xy[..., :1])], -1)  # (..., n, 3) camera-frame directions
    d = torch.nn.functional.normalize(x @ R, dim=-1)  # rows: (R^T x)^T = x^T R
    t = camera_centre(R, T)
    return torch.cat([d, t[..., None, :]], -2)


def points_to_25d(points, t_cam) -> torch.Tensor:
    """2.5D from 3D keypoints seen from a (virtual) camera centre (eq. 6 right side).

    Args:
        points: ``(..., n, 3)`` keypoints in the body frame; t_cam: ``(..., 3)`` camera centre in the body frame.
    Returns:
        ``(..., n + 1, 3)``: ``normalize(X_i - t_cam)`` then ``t_cam``. Differentiable in both inputs.
    """
    X, t = as_tensor(points, "points"), as_tensor(t_cam, "t_cam")
    check_last_dims(X, (3,), "points")
    check_last_dims(t, (3,), "t_cam")
    t = t.to(X.dtype)
    d = torch.nn.functional.normalize(X - t[..., None, :], dim=-1)
    t_b = t[..., None, :].expand(d.shape[:-2] + (1, 3))
    return torch.cat([d, t_b], -2)


def _line_distance(t1, d1, t2, d2, eps: float) -> torch.Tensor:
    """Distance between lines ``(t1, d1)`` and ``(t2, d2)``, unit ``d``; inputs broadcast to ``(..., 3)``."""
    c = torch.linalg.cross(d1, d2, dim=-1)
    cn = torch.linalg.norm(c, dim=-1)
    dt = t1 - t2
    skew = (dt * c).sum(-1).abs() / cn.clamp_min(eps)
    par = torch.linalg.norm(torch.linalg.cross(-dt, d1, dim=-1), dim=-1)
    return torch.where(cn > eps, skew, par)


def ray_distance(a, b, eps: float = PARALLEL_EPS) -> torch.Tensor:
    """Mean ray-to-ray distance between 2.5D items (docs/conventions.md).

    ``mean_i |(t - t') . (d_i x d'_i)| / |d_i x d'_i|``, with ``|(t' - t) x d_i|`` when ``|d_i x d'_i| < eps``.

    Args:
        a, b: ``(..., n + 1, 3)`` 2.5D items (broadcast against each other).
    Returns:
        ``(...)`` distances in the units of ``t_cam`` (metres).
    """
    a, b = as_tensor(a, "a"), as_tensor(b, "b")
    check_last_dims(a, (3,), "a")
    check_last_dims(b, (3,), "b")
    if a.shape[-2] != b.shape[-2] or a.shape[-2] < 2:
        raise ValueError(
            f"2.5D items must have the same number n + 1 >= 2 of rows, got {a.shape[-2]} and {b.shape[-2]}"
        )
    da, ta = a[..., :-1, :], a[..., -1:, :]
    db, tb = b[..., :-1, :], b[..., -1:, :]
    return _line_distance(ta, da, tb, db, eps).mean(-1)


def pairwise_ray_distance(A, B, eps: float = PARALLEL_EPS, block: int = 1024) -> torch.Tensor:
    """All-pairs :func:`ray_distance`, computed in blocks of rows so memory stays ``O(block * M * n)``.

    Args:
        A: ``(N, n + 1, 3)``; B: ``(M, n + 1, 3)``.
    Returns:
        ``(N, M)`` distances.
    """
    A, B = as_tensor(A, "A"), as_tensor(B, "B")
    if A.ndim != 3 or B.ndim != 3:
        raise ValueError(f"A and B must be (N, n+1, 3) and (M, n+1, 3), got {tuple(A.shape)} and {tuple(B.shape)}")
    out = torch.empty(A.shape[0], B.shape[0], dtype=torch.promote_types(A.dtype, B.dtype))
    for s in range(0, A.shape[0], block):
        out[s : s + block] = ray_distance(A[s : s + block, None], B[None], eps)
    return out


def rays_point_distance(item, points) -> torch.Tensor:
    """Distance of each 3D point to its ray: ``(..., n + 1, 3), (..., n, 3) -> (..., n)``.

    Zero when the item was made from these points (the round trip 3D -> 2D -> 2.5D).
    """
    item, X = as_tensor(item, "item"), as_tensor(points, "points")
    d, t = item[..., :-1, :], item[..., -1:, :]
    return torch.linalg.norm(torch.linalg.cross(X.to(d.dtype) - t, d, dim=-1), dim=-1)
