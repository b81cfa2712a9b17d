"""Similarity Procrustes alignment (Umeyama 1991), used by the BEHAVE evaluation protocol.

``similarity_procrustes(X, Y)`` finds the scale ``s > 0``, rotation ``R`` (``det R = +1``) and translation ``t``
minimising ``sum_i |s R x_i + t - y_i|^2``; :func:`apply_similarity` maps points with it.
"""

from __future__ import annotations

import numpy as np

from . import _checks

__all__ = ["apply_similarity", "similarity_procrustes"]


def similarity_procrustes(X: np.ndarray, Y: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity transform from ``X`` onto ``Y`` (corresponding rows).

    Umeyama's closed form: with centred points and ``Sigma = Yc^T Xc / N = U D V^T``,
    ``R = U S V^T`` where ``S = diag(1, 1, sign(det U det V))`` (the reflection correction, so ``R`` is a proper
    rotation even when the best orthogonal map is a reflection), ``s = tr(D S) / var(X)``,
    ``t = mean(Y) - s R mean(X)``.

    Args:
        X: ``(N, 3)`` source points (``N >= 3``, not all equal).
        Y: ``(N, 3)`` target points.

    Returns:
        ``(s, R, t)``: float scale, ``(3, 3)`` rotation, ``(3,)`` translation.

    Raises:
        ValueError: bad shapes, NaNs, fewer than 3 points, or all ``X`` at one point.
    """
    X = _checks.points(X, "X", min_rows=3)
    Y = _checks.points(Y, "Y", n=len(X))
    mx, my = X.mean(axis=0), Y.mean(axis=0)
    Xc, Yc = X - mx, Y - my
    var_x = float((Xc**2).sum() / len(X))
    if not var_x > 1e-300:
        raise ValueError("X: all points coincide, the similarity transform is undefined")
    sigma = Yc.T @ Xc / len(X)
    U, D, Vt = np.linalg.svd(sigma)
    S = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2] = -1.0
    R = (U * S) @ Vt
    s = float((D * S).sum() / var_x)
    t = my - s * R @ mx
    return s, R, t


def apply_similarity(X: np.ndarray, s: float, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``s * X @ R.T + t``.

    Args:
        X: ``(N, 3)`` points.
        s: scale.
        R: ``(3, 3)`` rotation.
        t: ``(3,)`` translation.

    Returns:
        ``(N, 3)`` transformed points.
    """
    X = _checks.points(X, "X")
    s = _checks.scalar(s, "s")
    R = _checks.array(R, "R", (3, 3))
    t = _checks.array(t, "t", (3,))
    return s * X @ R.T + t
