"""Rotation representations: axis-angle, 6D (Zhou et al. 2019) and 3x3 matrices, batched and differentiable.

All functions accept any leading batch shape ``(...)`` and work on torch tensors (numpy arrays are converted).
"""

from __future__ import annotations

import torch

from hoi.geometry._checks import as_tensor, check_finite, check_last_dims


def axis_angle_to_matrix(axis_angle) -> torch.Tensor:
    """Rodrigues' formula.

    Args:
        axis_angle: ``(..., 3)`` rotation vectors (direction = axis, norm = angle in radians).
    Returns:
        ``(..., 3, 3)`` rotation matrices. Smooth at zero (Taylor expansion below 1e-4 rad).
    """
    aa = as_tensor(axis_angle, "axis_angle")
    check_last_dims(aa, (3,), "axis_angle")
    check_finite(aa, "axis_angle")
    theta2 = (aa * aa).sum(-1, keepdim=True)
    small = theta2 < 1e-8
    theta2_safe = torch.where(small, torch.ones_like(theta2), theta2)
    theta = torch.sqrt(theta2_safe)
    # sin(t)/t and (1-cos t)/t^2 with series near zero so gradients stay finite.
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / theta2_safe)
    x, y, z = aa.unbind(-1)
    zero = torch.zeros_like(x)
    K = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(aa.shape[:-1] + (3, 3))
    eye = torch.eye(3, dtype=aa.dtype, device=aa.device).expand(K.shape)
    return eye + a[..., None] * K + b[..., None] * (K @ K)


def matrix_to_axis_angle(R) -> torch.Tensor:
    """Inverse of :func:`axis_angle_to_matrix`, through the unit quaternion (stable at 0 and pi).

    Args:
        R: ``(..., 3, 3)`` rotation matrices.
    Returns:
        ``(..., 3)`` rotation vectors with angle in ``[0, pi]``.
    """
    R = as_tensor(R, "R")
    check_last_dims(R, (3, 3), "R")
    check_finite(R, "R")
    q = _matrix_to_quaternion(R)  # (..., 4) w, x, y, z with w >= 0
    w, xyz = q[..., :1], q[..., 1:]
    s = torch.linalg.norm(xyz, dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, w)
    small = s < 1e-7
    scale = torch.where(
        small,
        2.0 / w.clamp_min(1e-12) * (1 - s * s / (3 * w * w).clamp_min(1e-12)),
        angle / torch.where(small, torch.ones_like(s), s),
    )
    return xyz * scale


def _matrix_to_quaternion(R: torch.Tensor) -> torch.Tensor:
    """``(..., 3, 3)`` -> ``(..., 4)`` quaternion (w, x, y, z), w >= 0, by the largest-pivot method."""
    m = R
    t = torch.stack(
        [
            1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
            1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        -1,
    )
    cands = torch.stack(
        [
            torch.stack(
                [t[..., 0], m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1
            ),
            torch.stack(
                [m[..., 2, 1] - m[..., 1, 2], t[..., 1], m[..., 1, 0] + m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0]], -1
            ),
            torch.stack(
                [m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] + m[..., 0, 1], t[..., 2], m[..., 2, 1] + m[..., 1, 2]], -1
            ),
            torch.stack(
                [m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] + m[..., 1, 2], t[..., 3]], -1
            ),
        ],
        -2,
    )  # (..., 4 candidates, 4)
    best = t.argmax(-1)
    q = torch.gather(cands, -2, best[..., None, None].expand(best.shape + (1, 4))).squeeze(-2)
    q = q / torch.linalg.norm(q, dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def rot6d_to_matrix(rot6d) -> torch.Tensor:
    """The 6D representation (first two matrix columns) to a rotation, by Gram-Schmidt.

    Args:
        rot6d: ``(..., 6)``, the columns ``a1 = rot6d[..., :3]``, ``a2 = rot6d[..., 3:]``.
    Returns:
        ``(..., 3, 3)`` rotation matrices whose first two columns span the same plane.
    """
    x = as_tensor(rot6d, "rot6d")
    check_last_dims(x, (6,), "rot6d")
    check_finite(x, "rot6d")
    a1, a2 = x[..., :3], x[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], -1)


def matrix_to_rot6d(R) -> torch.Tensor:
    """``(..., 3, 3)`` -> ``(..., 6)``: the first two columns, concatenated."""
    R = as_tensor(R, "R")
    check_last_dims(R, (3, 3), "R")
    return torch.cat([R[..., :, 0], R[..., :, 1]], -1)


def geodesic_angle(R1, R2) -> torch.Tensor:
    """Angle in radians of ``R1^T R2``: ``(..., 3, 3), (..., 3, 3) -> (...)``, in ``[0, pi]``."""
    R1, R2 = as_tensor(R1, "R1"), as_tensor(R2, "R2")
    check_last_dims(R1, (3, 3), "R1")
    check_last_dims(R2, (3, 3), "R2")
    rel = R1.transpose(-1, -2) @ R2
    return torch.linalg.norm(matrix_to_axis_angle(rel), dim=-1)
