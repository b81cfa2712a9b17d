"""The ray distance of docs/conventions.md as a fast batched kernel, and exact (brute force) top-k.

The kernel computes exactly :func:`hoi.geometry.ray_distance` (mean over keypoints of the skew-line
distance ``|(t - t') . (d x d')| / |d x d'|``, with the parallel fallback ``|(t' - t) x d|`` when
``|d x d'| <= eps``), from items packed once into a structure-of-arrays layout
(:class:`Packed`). In float64 it agrees with the torch reference to rounding (~1e-15 relative);
in float32 (the default inside the neighbour search, as pynndescent does too) to ~1e-6.

Note on the metric: two items whose cameras sit at the same point of the body frame have distance
0 whatever they show (all their rays meet at the camera centre). Near-identical frames of one
video are therefore each other's nearest neighbours; see ``groups`` in :func:`brute_force_knn` /
:func:`hoi.knn.nn_descent` and the paper mode's diversity rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi.geometry.rays import PARALLEL_EPS
from hoi.items.checks import as_items
from hoi.knn import _kernels as K

__all__ = ["Packed", "pack", "pair_distances", "cross_distances", "brute_force_knn", "view_differences"]

#: The parallel switch is checked exactly for ray pairs with ``|d x d'|^2`` below this factor times eps^2.
_EPS_WIDEN = 1.01


@dataclass(frozen=True)
class Packed:
    """2.5D items in the kernels' layout.

    Attributes:
        D: ``(N, 3, npad)`` ray directions, structure of arrays, zero-padded to ``npad`` (multiple of 8).
        T: ``(N, 3)`` camera centres.
        n: number of real rays (keypoints).
        params: ``(pad (npad,), n, eps2, eps)`` tuple passed to the kernels.
    """

    D: np.ndarray
    T: np.ndarray
    n: int
    params: tuple

    def __len__(self) -> int:
        return int(self.D.shape[0])

    @property
    def dtype(self):
        return self.D.dtype

    def transposed(self, rays: int = 8):
        """``DT (3, rays, N)`` (the first ``rays`` directions, zero-padded) and ``TT (3, N)``, item-contiguous."""
        DT = np.ascontiguousarray(np.transpose(self.D[:, :, :rays], (1, 2, 0)))
        return DT, np.ascontiguousarray(self.T.T)


def pack(items, dtype=np.float64, eps: float = PARALLEL_EPS) -> Packed:
    """Pack ``(N, n + 1, 3)`` 2.5D items (numpy or torch) for the kernels, in ``dtype`` (float32/float64)."""
    X = as_items(items)
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    N, n1, _ = X.shape
    n = n1 - 1
    npad = -(-n // 8) * 8
    D = np.zeros((N, 3, npad), dtype=dtype)
    D[:, :, :n] = np.transpose(X[:, :n, :], (0, 2, 1))
    T = np.ascontiguousarray(X[:, n, :], dtype=dtype)
    pad = np.zeros(npad, dtype=dtype)
    pad[n:] = 1.0
    eps2 = dtype.type((eps * _EPS_WIDEN) ** 2)
    return Packed(D, T, n, (pad, np.int64(n), eps2, np.float64(eps)))


def _packed(items, dtype=np.float64) -> Packed:
    return items if isinstance(items, Packed) else pack(items, dtype)


def _pairs(items, i, j, dtype) -> tuple[Packed, np.ndarray, np.ndarray]:
    """The packed items and the checked ``(M,)`` int64 index arrays of a pair query."""
    P = _packed(items, dtype)
    i = np.ascontiguousarray(i, dtype=np.int64).ravel()
    j = np.ascontiguousarray(j, dtype=np.int64).ravel()
    if i.shape != j.shape:
        raise ValueError(f"i and j must have the same length, got {i.shape} and {j.shape}")
    for name, a in (("i", i), ("j", j)):
        if a.size and (a.min() < 0 or a.max() >= len(P)):
            raise IndexError(f"{name} out of range for {len(P)} items")
    return P, i, j


def pair_distances(items, i, j, dtype=np.float64) -> np.ndarray:
    """Ray distances of item pairs: ``d(X[i[m]], X[j[m]])``.

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items, or a :class:`Packed`.
        i, j: ``(M,)`` integer indices.
    Returns:
        ``(M,)`` float64.
    """
    P, i, j = _pairs(items, i, j, dtype)
    return K.pair_dist(P.D, P.T, i, j, P.params)


def view_differences(items, i, j, dtype=np.float64) -> np.ndarray:
    """Viewpoint differences of item pairs, the measure of the paper mode's diversity rule (the authors'
    ``kps3d_distance``): every one of the ``n + 1`` points of an item (ray directions and camera centre) divided
    by its own Euclidean norm (a zero point stays zero), then the mean of ``|X^_i - X^_j|`` over all
    ``(n + 1) * 3`` coordinates. Unit-free; 0 for identical views, about 0.2 for views ~20-35 degrees apart.

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items, or a :class:`Packed`.
        i, j: ``(M,)`` integer indices.
    Returns:
        ``(M,)`` float64.
    """
    P, i, j = _pairs(items, i, j, dtype)
    return K.pair_view_diff(P.D, P.T, i, j, np.int64(P.n))


def cross_distances(A, B, dtype=np.float64) -> np.ndarray:
    """All-pairs ray distances ``(NA, n + 1, 3), (NB, n + 1, 3) -> (NA, NB)`` float64 (memory ``NA * NB``)."""
    PA, PB = _packed(A, dtype), _packed(B, dtype)
    if PA.n != PB.n:
        raise ValueError(f"items have different numbers of keypoints: {PA.n} and {PB.n}")
    return K.cross_dist(PA.D, PA.T, PB.D, PB.T, PA.params)


def _check_groups(groups, N):
    if groups is None:
        return np.zeros(N, dtype=np.int64), False
    g = np.asarray(groups)
    if g.shape != (N,):
        raise ValueError(f"groups must have shape ({N},), got {g.shape}")
    _, inv = np.unique(g, return_inverse=True)
    return inv.astype(np.int64), True


def brute_force_knn(
    items, k: int, queries=None, groups=None, dtype=np.float64, query_block: int = 32, db_block: int = 2048
):
    """Exact top-``k`` by ray distance, tiled (memory ``O(Q k)``; time ``O(Q N)`` distances).

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items (or :class:`Packed`).
        k: neighbours per query.
        queries: ``(Q,)`` indices of the query items (default all); a query never returns itself.
        groups: ``(N,)`` optional labels; items of the query's group are excluded.
        dtype: arithmetic of the search (distances returned are float64 of that arithmetic).
    Returns:
        ``ids (Q, k)`` int64 and ``dist (Q, k)`` float64 sorted ascending; ``-1`` / ``inf`` where
        fewer than ``k`` items are eligible.
    """
    P = _packed(items, dtype)
    N = len(P)
    k = int(k)
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    q = np.arange(N, dtype=np.int64) if queries is None else np.ascontiguousarray(queries, dtype=np.int64)
    if q.size and (q.min() < 0 or q.max() >= N):
        raise IndexError(f"queries out of range for {N} items")
    g, use_g = _check_groups(groups, N)
    return K.brute_topk(P.D[q], P.T[q], q, g[q], P.D, P.T, g, use_g, k, P.params, int(query_block), int(db_block))
