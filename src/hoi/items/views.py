"""The 2.5D items of a 3D layout seen from virtual cameras (the flow's 3D supervision, the prior diagnosis's
in-sample flow)."""

from __future__ import annotations

import numpy as np
import torch

from hoi.geometry import points_to_25d


def virtual_views(layouts: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """2.5D items of each layout seen from each of its camera centres.

    Args:
        layouts: ``(N, n, 3)`` 3D keypoints (body frame); centres: ``(N, V, 3)`` camera centres.
    Returns:
        ``(N, V, n + 1, 3)`` float32 (:func:`hoi.geometry.points_to_25d`: unit rays towards the points, then the
        centre).
    """
    L = torch.as_tensor(np.asarray(layouts, dtype=np.float64))
    C = torch.as_tensor(np.asarray(centres, dtype=np.float64))
    if L.ndim != 3 or C.ndim != 3 or C.shape[0] != L.shape[0] or C.shape[-1] != 3:
        raise ValueError(f"layouts (N, n, 3) and centres (N, V, 3) expected, got {tuple(L.shape)}, {tuple(C.shape)}")
    items = points_to_25d(L[:, None].expand(-1, C.shape[1], -1, -1), C)
    return items.numpy().astype(np.float32)
