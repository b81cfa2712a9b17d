"""Input validation shared by the metric modules (shapes, finiteness, emptiness)."""

from __future__ import annotations

import numpy as np

from hoi.objects.surface import as_faces as faces
from hoi.objects.surface import as_points as points

__all__ = ["array", "faces", "points", "scalar"]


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


def scalar(x, name: str) -> float:
    """``x`` as a finite float, else ``ValueError``."""
    try:
        v = float(np.asarray(x, dtype=np.float64).reshape(()))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite scalar, got {x!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v
