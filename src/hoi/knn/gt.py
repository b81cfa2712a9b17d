"""Ground-truth grouping for the synthetic world, and grouping quality statistics.

In the synthetic world every frame has a true 3D layout (body joints and object keypoints in the
body frame), an archetype (the interaction it was drawn from) and a video. The ``gt`` grouping
gives each frame the ``k`` frames of the same archetype from OTHER videos with the smallest true
layout distance (mean keypoint distance, metres): the "other views of the same interaction" that
the 2D-only grouping tries to find. :func:`grouping_stats` measures any grouping against these
labels.
"""

from __future__ import annotations

import time

import numpy as np

from hoi.knn.descent import DEFAULT_K, KnnResult, _summary, check_k
from hoi.knn.distance import pair_distances

__all__ = ["layout_distance", "gt_neighbours", "grouping_stats"]


def layout_distance(A, B) -> np.ndarray:
    """Mean keypoint distance: ``(..., n, 3), (..., n, 3) -> (...)`` (broadcast), metres."""
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    return np.linalg.norm(A - B, axis=-1).mean(-1)


def gt_neighbours(
    layouts,
    archetype,
    video,
    k: int = DEFAULT_K,
    *,
    items=None,
    max_distance: float | None = None,
    shrink_k: bool = False,
    max_block_elems: int = 1 << 24,
) -> KnnResult:
    """``k`` nearest frames of the same archetype in other videos, by true 3D layout distance.

    Args:
        layouts: ``(N, n, 3)`` true keypoints in the body frame.
        archetype: ``(N,)`` archetype labels; video: ``(N,)`` video labels.
        k: neighbours per item.
        items: optional ``(N, n + 1, 3)`` 2.5D items; then ``distances`` are their ray distances.
        max_distance: drop neighbours whose layout distance exceeds this (-1 / inf).
        shrink_k: with fewer than ``k + 1`` items use ``k = N - 1`` (warning) instead of ``ValueError``.
        max_block_elems: memory bound of one block of pairwise keypoint differences.
    Returns:
        :class:`KnnResult`: ``neighbours (N, k)`` (-1 where fewer eligible frames), ``key (N, k)`` the
        layout distances, ``distances (N, k)`` the ray distances if ``items`` else the layout
        distances; rows sorted by layout distance. ``stats["short_items"]``: items with fewer than
        ``k`` eligible frames.
    """
    t0 = time.perf_counter()
    L = np.asarray(layouts, dtype=np.float64)
    if L.ndim != 3 or L.shape[-1] != 3:
        raise ValueError(f"layouts must be (N, n, 3), got shape {L.shape}")
    N, n, _ = L.shape
    arch = np.asarray(archetype)
    vid = np.asarray(video)
    if arch.shape != (N,) or vid.shape != (N,):
        raise ValueError(f"archetype and video must have shape ({N},), got {arch.shape} and {vid.shape}")
    if items is not None and len(items) != N:
        raise ValueError(f"items must have one row per layout: {len(items)} items for {N} layouts")
    k = check_k(N, k, shrink_k)
    ids = np.full((N, k), -1, dtype=np.int64)
    key = np.full((N, k), np.inf)
    _, a_inv = np.unique(arch, return_inverse=True)
    _, v_inv = np.unique(vid, return_inverse=True)
    for a in np.unique(a_inv):
        mem = np.flatnonzero(a_inv == a)
        M = mem.size
        rows = max(1, int(max_block_elems // max(1, M * n * 3)))
        for s in range(0, M, rows):
            q = mem[s : s + rows]
            D = layout_distance(L[q][:, None], L[mem][None])  # (rows, M)
            D[v_inv[q][:, None] == v_inv[mem][None]] = np.inf  # same video (and self)
            kk = min(k, M)
            part = np.argpartition(D, kk - 1, axis=1)[:, :kk] if kk < M else np.tile(np.arange(M), (len(q), 1))
            dsel = np.take_along_axis(D, part, 1)
            order = np.argsort(dsel, axis=1, kind="stable")
            part = np.take_along_axis(part, order, 1)
            dsel = np.take_along_axis(dsel, order, 1)
            ok = np.isfinite(dsel)
            ids[q, :kk] = np.where(ok, mem[part], -1)
            key[q, :kk] = np.where(ok, dsel, np.inf)
    dropped = 0
    if max_distance is not None:
        far = (key > float(max_distance)) & (ids >= 0)
        dropped = int(far.sum())
        ids[far] = -1
        key[far] = np.inf
        order = np.argsort(key, axis=1, kind="stable")
        ids = np.take_along_axis(ids, order, 1)
        key = np.take_along_axis(key, order, 1)
    if items is not None:
        valid = ids >= 0
        dist = np.full((N, k), np.inf)
        rr, cc = np.nonzero(valid)
        dist[rr, cc] = pair_distances(items, rr, ids[rr, cc])
    else:
        dist = key.copy()
    stats = {
        "mode": "gt",
        "k": k,
        "n_items": N,
        "iterations": 0,
        "update_rate": [],
        "distance_evals": 0,
        "time_s": time.perf_counter() - t0,
        "dropped": dropped,
        "short_items": int(np.sum((ids < 0).any(axis=1))),
        "distance_kind": "ray" if items is not None else "layout",
        "mean_layout_distance": float(key[np.isfinite(key)].mean()) if np.isfinite(key).any() else float("nan"),
    }
    stats.update(_summary(dist))
    return KnnResult(ids, dist, key, stats)


def grouping_stats(neighbours, archetype, video) -> dict:
    """Quality of a grouping against labels.

    Args:
        neighbours: ``(N, k)`` ids (-1 = none); archetype, video: ``(N,)`` labels.
    Returns:
        ``purity``: fraction of (valid) neighbours with the item's archetype; ``other_video``:
        fraction from another video; ``chance_purity``: purity of uniformly random neighbours
        ``sum_a n_a (n_a - 1) / (N (N - 1))``; ``chance_other_video`` likewise; ``valid_fraction``;
        ``items_pure``: fraction of items whose valid neighbours all share its archetype.
    """
    nb = np.asarray(neighbours)
    arch = np.asarray(archetype)
    vid = np.asarray(video)
    N = nb.shape[0]
    if nb.ndim != 2 or arch.shape != (N,) or vid.shape != (N,):
        raise ValueError(f"neighbours must be (N, k) and labels (N,), got {nb.shape}, {arch.shape}, {vid.shape}")
    valid = nb >= 0
    safe = np.where(valid, nb, 0)
    same_a = (arch[safe] == arch[:, None]) & valid
    other_v = (vid[safe] != vid[:, None]) & valid
    nv = int(valid.sum())

    def chance(lab):
        _, c = np.unique(lab, return_counts=True)
        return float((c * (c - 1)).sum() / (N * (N - 1))) if N > 1 else float("nan")

    item_pure = np.where(valid.any(1), (same_a | ~valid).all(1), False)
    return {
        "purity": float(same_a.sum() / nv) if nv else float("nan"),
        "other_video": float(other_v.sum() / nv) if nv else float("nan"),
        "chance_purity": chance(arch),
        "chance_other_video": 1.0 - chance(vid),
        "valid_fraction": float(nv / max(nb.size, 1)),
        "items_pure": float(item_pure.mean()) if N else float("nan"),
    }
