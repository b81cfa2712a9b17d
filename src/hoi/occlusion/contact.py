"""Contact candidates of one frame from its occlusion map and the category's mean occlusion map (paper eq. for
``C_h`` and ``C_o``)."""

from __future__ import annotations

import numpy as np


def contact_candidates(frame_bits, mean_map, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """``C = {i | c_i * c̄_i > eta}`` and the weights ``c_i * c̄_i`` of its members.

    Args:
        frame_bits: ``(V,)`` the frame's occlusion map ``c`` (bool, or numbers in [0, 1]).
        mean_map: ``(V,)`` the mean occlusion map ``c̄`` (floats in [0, 1]).
        eta: the contact threshold (strict: a product equal to ``eta`` is not a candidate).
    Returns:
        ``(indices (N,) int64 ascending, weights (N,) float64)``.
    Raises:
        ValueError: shape mismatch, non-finite or out-of-range values, a non-finite ``eta``.
    """
    if hasattr(frame_bits, "detach"):
        frame_bits = frame_bits.detach().cpu().numpy()
    if hasattr(mean_map, "detach"):
        mean_map = mean_map.detach().cpu().numpy()
    c = np.asarray(frame_bits)
    m = np.asarray(mean_map)
    if c.ndim != 1:
        raise ValueError(f"frame_bits must have shape (V,), got {c.shape}")
    if m.shape != c.shape:
        raise ValueError(f"mean_map must have the shape of frame_bits {c.shape}, got {m.shape}")
    for name, a in (("frame_bits", c), ("mean_map", m)):
        if not (a.dtype == bool or np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
            raise ValueError(f"{name} must be numeric or boolean, got dtype {a.dtype}")
    c = c.astype(np.float64)
    m = m.astype(np.float64)
    for name, a in (("frame_bits", c), ("mean_map", m)):
        if not np.isfinite(a).all():
            raise ValueError(f"{name} contains NaN or infinite values")
        if a.size and (a.min() < 0 or a.max() > 1):
            raise ValueError(f"{name} must lie in [0, 1], got values in [{a.min()}, {a.max()}]")
    try:
        eta = float(eta)
    except (TypeError, ValueError):
        raise ValueError(f"eta must be a real number, got {eta!r}") from None
    if not np.isfinite(eta):
        raise ValueError(f"eta must be finite, got {eta}")
    w = c * m
    idx = np.flatnonzero(w > eta).astype(np.int64)
    return idx, w[idx]
