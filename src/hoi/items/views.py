"""The 2.5D items of a 3D layout seen from cameras: virtual ones (the flow's 3D supervision, the prior diagnosis's
in-sample flow) or the true one (:func:`true_items`, the oracle of annotation)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
import torch

from hoi.geometry import points_to_25d
from hoi.tables.truth import true_layouts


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


def true_items(truth: Mapping[str, str | os.PathLike], video: Sequence[str], frame_id: Sequence[int]) -> np.ndarray:
    """The true 2.5D items ``(N, 22 + K + 1, 3)`` float32 of the given frames, i.e. the items an annotation without
    error would give: the true keypoints seen from the true camera centre (:func:`hoi.geometry.points_to_25d` of
    :func:`hoi.tables.truth.true_layouts`, from the truth tables ``{video: path}``)."""
    L, C = true_layouts(truth, video, frame_id)
    return points_to_25d(torch.as_tensor(L), torch.as_tensor(C)).numpy().astype(np.float32)
