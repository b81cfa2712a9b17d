"""The shape and finiteness check every function on 2.5D items shares."""

from __future__ import annotations

import numpy as np


def as_items(items) -> np.ndarray:
    """``items`` (numpy, torch or nested lists) -> float64 numpy ``(N, n + 1, 3)``: ``n`` unit rays, then the
    camera centre (docs/conventions.md). ValueError for another shape or a non-finite value (naming the items)."""
    if hasattr(items, "detach"):
        items = items.detach().cpu().numpy()
    X = np.asarray(items, dtype=np.float64)
    if X.ndim != 3 or X.shape[-1] != 3 or X.shape[-2] < 2:
        raise ValueError(f"2.5D items must be (N, n + 1, 3) with n >= 1, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        bad = np.flatnonzero(~np.isfinite(X).all(axis=(1, 2)))
        raise ValueError(f"2.5D items contain non-finite values (items {bad[:10].tolist()}...)")
    return X
