"""Input validation shared by the occlusion functions (every failure is a ValueError naming the problem)."""

from __future__ import annotations

import numbers

import numpy as np

from hoi.tables import unpack_mask


def vertices(v, name: str) -> np.ndarray:
    """``(V, 3)`` finite float64 array (torch tensors are accepted and detached)."""
    if hasattr(v, "detach"):
        v = v.detach().cpu().numpy()
    a = np.asarray(v)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (V, 3), got {a.shape}")
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise ValueError(f"{name} must be numeric, got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if not np.isfinite(a).all():
        bad = int((~np.isfinite(a)).any(axis=1).sum())
        raise ValueError(f"{name} contain NaN or infinite values ({bad} vertices)")
    return a


def faces(f, num_vertices: int, name: str) -> np.ndarray:
    """``(F, 3)`` int64 indices into ``num_vertices`` vertices."""
    if hasattr(f, "detach"):
        f = f.detach().cpu().numpy()
    a = np.asarray(f)
    if a.size == 0:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (F, 3), got {a.shape}")
    if not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{name} must be integer vertex indices, got dtype {a.dtype}")
    a = a.astype(np.int64, copy=False)
    if a.size and (a.min() < 0 or a.max() >= num_vertices):
        raise ValueError(f"{name} index out of range [0, {num_vertices}): min {int(a.min())}, max {int(a.max())}")
    return a


def image_size(width, height) -> tuple[int, int]:
    out = []
    for name, val in (("width", width), ("height", height)):
        if isinstance(val, (bool, np.bool_)) or not isinstance(val, numbers.Integral) or int(val) <= 0:
            raise ValueError(f"{name} must be a positive integer, got {val!r}")
        out.append(int(val))
    return out[0], out[1]


def intrinsics(K) -> tuple[float, float, float, float]:
    """``(fx, fy, cx, cy)`` from a 4-sequence, a 3x3 matrix, or an object with ``fx, fy, cx, cy`` attributes."""
    if all(hasattr(K, a) for a in ("fx", "fy", "cx", "cy")):
        vals = [K.fx, K.fy, K.cx, K.cy]
    else:
        if hasattr(K, "detach"):
            K = K.detach().cpu().numpy()
        try:
            a = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"K must be (fx, fy, cx, cy) or a 3x3 matrix, got {K!r}") from None
        if a.shape == (4,):
            vals = list(a)
        elif a.shape == (3, 3):
            vals = [a[0, 0], a[1, 1], a[0, 2], a[1, 2]]
        else:
            raise ValueError(f"K must be (fx, fy, cx, cy) or a 3x3 matrix, got shape {a.shape}")
    try:
        fx, fy, cx, cy = (float(x) for x in vals)
    except (TypeError, ValueError):
        raise ValueError(f"K must hold real numbers, got {vals!r}") from None
    if not all(np.isfinite([fx, fy, cx, cy])):
        raise ValueError(f"K must be finite, got fx={fx}, fy={fy}, cx={cx}, cy={cy}")
    if fx <= 0 or fy <= 0:
        raise ValueError(f"K focal lengths must be positive, got fx={fx}, fy={fy}")
    return fx, fy, cx, cy


def mask(m, width: int, height: int, name: str) -> np.ndarray:
    """``(H, W)`` bool from a bool array, a 0/1 numeric array, or packed bytes (:func:`hoi.tables.pack_mask`)."""
    if isinstance(m, (bytes, bytearray, memoryview)):
        try:
            return unpack_mask(bytes(m), height, width)
        except ValueError as e:
            raise ValueError(f"{name}: {e}") from None
    if hasattr(m, "detach"):
        m = m.detach().cpu().numpy()
    a = np.asarray(m)
    if a.shape != (height, width):
        raise ValueError(f"{name} must have shape (height, width) = ({height}, {width}), got {a.shape}")
    if a.dtype == bool:
        return a
    if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ValueError(f"{name} must be boolean, got dtype {a.dtype}")
    if not np.isin(a, (0, 1)).all():
        raise ValueError(f"{name} must be binary (0/1 or bool); got values other than 0 and 1")
    return a.astype(bool)


def positive(x, name: str, allow_zero: bool = True) -> float:
    try:
        f = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {x!r}") from None
    if not np.isfinite(f) or f < 0 or (f == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite {'non-negative' if allow_zero else 'positive'} number, got {x!r}")
    return f
