"""Binary masks as compact bytes (``numpy.packbits``), for Parquet binary columns (person and object masks,
occlusion bits)."""

from __future__ import annotations

import numpy as np


def pack_mask(mask: np.ndarray) -> bytes:
    """``(H, W)`` bool -> packed bytes (row-major, 8 pixels a byte)."""
    return np.packbits(np.asarray(mask, dtype=bool).reshape(-1)).tobytes()


def unpack_mask(data: bytes, height: int, width: int) -> np.ndarray:
    """Inverse of :func:`pack_mask`: ``(H, W)`` bool. Raises ValueError when the byte count does not fit."""
    n = height * width
    if len(data) != (n + 7) // 8:
        raise ValueError(f"packed mask has {len(data)} bytes, expected {(n + 7) // 8} for {height}x{width}")
    return np.unpackbits(np.frombuffer(data, dtype=np.uint8), count=n).astype(bool).reshape(height, width)
