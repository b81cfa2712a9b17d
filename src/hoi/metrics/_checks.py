"""Input validation shared by the metric modules (shapes, finiteness, emptiness)."""

from __future__ import annotations

import numpy as np


def points(x, name: str, n: int | None = None, min_rows: int = 1) -> np.ndarray:
    """``x`` as a finite float64 ``(N, 3)`` array (``N == n`` if given, ``N >= min_rows``), else ``ValueError``."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric (N, 3) array ({e})") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
    if a.shape[0] < min_rows:
        raise ValueError(
            f"{name} is empty" if min_rows == 1 else f"{name} needs at least {min_rows} points, got {a.shape[0]}"
        )
    if not np.isfinite(a).all():
        raise ValueError(f"{name} holds NaN or infinite values")
    return a


def array(x, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``x`` as a finite float64 array of exactly ``shape``, else ``ValueError``."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric array of shape {shape} ({e})") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} holds NaN or infinite values")
    return a


def faces(f, name: str, num_vertices: int) -> np.ndarray:
    """``f`` as an int64 ``(F, 3)`` index array into ``num_vertices`` vertices, else ``ValueError``."""
    a = np.asarray(f)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (F, 3), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    if not np.issubdtype(a.dtype, np.integer):
        if not np.issubdtype(a.dtype, np.floating) or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
            raise ValueError(f"{name} must hold integer vertex indices, got dtype {a.dtype}")
    a = a.astype(np.int64)
    if a.min() < 0 or a.max() >= num_vertices:
        raise ValueError(f"{name} indexes vertices outside [0, {num_vertices}): range [{a.min()}, {a.max()}]")
    return a


def scalar(x, name: str) -> float:
    """``x`` as a finite float, else ``ValueError``."""
    try:
        v = float(np.asarray(x, dtype=np.float64).reshape(()))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite scalar, got {x!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v
