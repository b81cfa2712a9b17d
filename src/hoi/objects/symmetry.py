"""Rotational symmetries of object templates and symmetry-aware rotation errors.

An object whose template vertices satisfy ``{S v} == {v}`` (as a surface) for a rotation
``S`` looks the same under the poses ``R`` and ``R @ S`` (docs/conventions.md: ``X = s V R^T + t``).
:class:`Symmetry` describes the set of such ``S`` for a category:

- ``rotations (G, 3, 3)``: a finite group of rotations (element 0 is the identity);
- ``axis (3,)`` or ``None``: a continuous symmetry, every rotation about ``axis`` (through
  the template origin); combined with the finite group, the full set is
  ``{S_g @ Rot(axis, theta)}``. Finite elements must map the axis to ``+-axis``;
- ``spherical``: every rotation (a ball); rotation is then unobservable.

Functions accept numpy arrays, or torch tensors (computed in torch, same dtype/device).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Symmetry",
    "axis_angle_matrix",
    "geodesic_angle",
    "rotation_error_deg",
    "symmetric_rotations",
]


def axis_angle_matrix(axis, angle) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` about unit ``axis (3,)`` by ``angle (...)`` radians (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    th = np.asarray(angle, dtype=np.float64)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    s = np.sin(th)[..., None, None]
    c = np.cos(th)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


@dataclass(frozen=True, eq=False)
class Symmetry:
    """Rotational symmetry of a template (see module docstring).

    Attributes:
        rotations: ``(G, 3, 3)`` float64 finite group elements, ``rotations[0]`` = identity.
        names: ``(G,)`` names of the group elements (``"identity"`` first).
        axis: ``(3,)`` unit continuous-symmetry axis, or ``None``.
        spherical: every rotation is a symmetry (overrides the rest).
    """

    rotations: np.ndarray = field(default_factory=lambda: np.eye(3)[None])
    names: tuple[str, ...] = ("identity",)
    axis: np.ndarray | None = None
    spherical: bool = False

    def __post_init__(self):
        R = np.asarray(self.rotations, dtype=np.float64).reshape(-1, 3, 3)
        if not np.allclose(R[0], np.eye(3), atol=1e-9):
            raise ValueError("Symmetry.rotations[0] must be the identity")
        if not np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-6) or np.any(np.linalg.det(R) < 0):
            raise ValueError("Symmetry.rotations must be proper rotations")
        R.setflags(write=False)
        object.__setattr__(self, "rotations", R)
        if len(self.names) != len(R):
            raise ValueError("Symmetry.names must have one entry per rotation")
        object.__setattr__(self, "names", tuple(self.names))
        if self.axis is not None:
            a = np.asarray(self.axis, dtype=np.float64).reshape(3)
            a = a / np.linalg.norm(a)
            a.setflags(write=False)
            object.__setattr__(self, "axis", a)
            Ra = R @ a
            if not np.all(np.abs(np.abs(Ra @ a) - 1.0) < 1e-6):
                raise ValueError("finite symmetry elements must map the continuous axis to +-axis")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def none(cls) -> Symmetry:
        """No symmetry (identity only)."""
        return cls()

    @classmethod
    def ball(cls) -> Symmetry:
        """Full SO(3) symmetry."""
        return cls(spherical=True)

    # ------------------------------------------------------------------ properties
    @property
    def kind(self) -> str:
        """``"none" | "discrete" | "continuous" | "continuous+discrete" | "spherical"``."""
        if self.spherical:
            return "spherical"
        g = len(self.rotations) > 1
        if self.axis is None:
            return "discrete" if g else "none"
        return "continuous+discrete" if g else "continuous"

    @property
    def order(self) -> int:
        """Number of finite group elements ``G``."""
        return len(self.rotations)

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        ax = None if self.axis is None else np.round(self.axis, 4).tolist()
        return f"Symmetry(kind={self.kind!r}, names={self.names}, axis={ax})"


# ----------------------------------------------------------------------------- backends
def _is_torch(x) -> bool:
    try:
        import torch
    except ImportError:  # pragma: no cover
        return False
    return isinstance(x, torch.Tensor)


def _const(x, like):
    """Convert numpy constant ``x`` to the array type / dtype / device of ``like``."""
    if _is_torch(like):
        import torch

        return torch.as_tensor(np.array(x), dtype=like.dtype, device=like.device)
    return np.asarray(x, dtype=np.float64)


def _angle_from_matrix(M):
    """Geodesic angle (radians) of rotation matrices ``M (..., 3, 3)``, robust near 0 and pi."""
    if _is_torch(M):
        import torch

        tr = M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2]
        v = torch.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
        return torch.atan2(torch.linalg.norm(v, dim=-1) * 0.5, (tr - 1.0) * 0.5)
    tr = np.trace(M, axis1=-2, axis2=-1)
    v = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return np.arctan2(np.linalg.norm(v, axis=-1) * 0.5, (tr - 1.0) * 0.5)


def _vec_angle(a, b):
    """Angle (radians) between vectors ``a (..., 3)`` and ``b (..., 3)``."""
    if _is_torch(a):
        import torch

        a, b = torch.broadcast_tensors(a, b)
        return torch.atan2(torch.linalg.norm(torch.cross(a, b, dim=-1), dim=-1), (a * b).sum(-1))
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1))


def geodesic_angle(R1, R2):
    """Plain geodesic angle in radians between rotations ``R1 (..., 3, 3)`` and ``R2 (..., 3, 3)``; ``(...)``."""
    return _angle_from_matrix(_swap(R1) @ R2)


def _swap(R):
    return R.transpose(-1, -2) if _is_torch(R) else np.swapaxes(R, -1, -2)


def rotation_error_deg(R_pred, R_true, symmetry: Symmetry | None = None):
    """Symmetry-aware rotation error in degrees.

    Args:
        R_pred: ``(..., 3, 3)`` predicted rotations.
        R_true: ``(..., 3, 3)`` ground-truth rotations (broadcastable with ``R_pred``).
        symmetry: the category's :class:`Symmetry` (``None``: no symmetry).

    Returns:
        ``(...)`` ``min_S angle(R_pred, R_true @ S)`` over the symmetry set, in degrees:
        finite group: a minimum over the elements; continuous axis ``a``: the closed form
        ``angle(R_pred a, R_true S_g a)`` (the minimum over all rotations about ``a``,
        minimised over the finite elements ``S_g`` too); spherical: 0.
    """
    torch_mode = _is_torch(R_pred) or _is_torch(R_true)
    if torch_mode:
        import torch

        ref = R_pred if _is_torch(R_pred) else R_true
        R_pred = torch.as_tensor(R_pred, dtype=ref.dtype, device=ref.device)
        R_true = torch.as_tensor(R_true, dtype=ref.dtype, device=ref.device)
    else:
        R_pred = np.asarray(R_pred, dtype=np.float64)
        R_true = np.asarray(R_true, dtype=np.float64)
    sym = symmetry if symmetry is not None else Symmetry.none()
    if sym.spherical:
        shape = np.broadcast_shapes(tuple(R_pred.shape[:-2]), tuple(R_true.shape[:-2]))
        if torch_mode:
            return torch.zeros(shape, dtype=R_pred.dtype, device=R_pred.device)
        return np.zeros(shape)
    S = _const(sym.rotations, R_pred)  # (G, 3, 3)
    Rt = R_true[..., None, :, :] @ S  # (..., G, 3, 3)
    Rp = R_pred[..., None, :, :]
    if sym.axis is None:
        ang = _angle_from_matrix(_swap(Rp) @ Rt)
    else:
        a = _const(sym.axis, R_pred)
        ang = _vec_angle((Rp @ a[:, None])[..., 0], (Rt @ a[:, None])[..., 0])
    if torch_mode:
        return torch.rad2deg(ang.min(dim=-1).values)
    return np.degrees(ang.min(axis=-1))


def symmetric_rotations(R, symmetry: Symmetry | None = None, n_continuous: int = 36):
    """All rotations equivalent to ``R`` under ``symmetry`` (for min-over-alternatives losses).

    Args:
        R: ``(..., 3, 3)`` rotations (numpy or torch).
        symmetry: the category's :class:`Symmetry`.
        n_continuous: samples ``theta_k = 2 pi k / n`` of a continuous axis.

    Returns:
        ``(..., N, 3, 3)`` with ``N = G * n_continuous`` (continuous axis) or ``N = G``;
        alternative ``g * n_continuous + k`` is ``R @ S_g @ Rot(axis, theta_k)``; element 0
        is ``R`` itself. Spherical symmetry returns ``R[..., None, :, :]`` (``N = 1``):
        rotation is unobservable, so rotation terms should be dropped instead.
    """
    sym = symmetry if symmetry is not None else Symmetry.none()
    if sym.spherical:
        return R[..., None, :, :]
    alts = sym.rotations
    if sym.axis is not None:
        th = 2.0 * np.pi * np.arange(int(n_continuous)) / int(n_continuous)
        C = axis_angle_matrix(sym.axis, th)  # (n, 3, 3)
        alts = (alts[:, None] @ C[None]).reshape(-1, 3, 3)
    if not _is_torch(R):
        R = np.asarray(R, dtype=np.float64)
    return R[..., None, :, :] @ _const(alts, R)
