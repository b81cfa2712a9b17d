"""Top-k neighbour grouping of 2.5D items by NN-descent (Dong et al. 2011), plain or with the paper's rules.

See :mod:`hoi.knn` for the algorithm, the paper mode's interpretation and the defaults.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from hoi.items.checks import as_items
from hoi.knn import _kernels as K
from hoi.knn.distance import Packed, _check_groups, brute_force_knn, pack

__all__ = [
    "KnnResult",
    "MODES",
    "DEFAULT_K",
    "DEFAULT_K_BEHAVE",
    "check_k",
    "nn_descent",
    "exact_knn",
    "finalize",
    "paper_offer",
]

MODES = ("plain", "paper", "gt")
#: The paper's cluster size on WildHOI (supplementary) and on BEHAVE (main text).
DEFAULT_K = 16
DEFAULT_K_BEHAVE = 8

#: Exploration tiles: block size, rays in the pruning lower bound, buffer slots per block item.
_EXPLORE_BLOCK = 256
_EXPLORE_RAYS = 8
_EXPLORE_SLOT = 8
#: Entries of the pair buffer (16 bytes each): bounds the join block size.
_MAX_BUFFER = 1 << 22
#: Paper mode: rejected candidates remembered per item (until its cluster changes).
_PAPER_MEMO = 16


@dataclass
class KnnResult:
    """Neighbours of ``N`` items.

    Attributes:
        neighbours: ``(N, k)`` int64 item ids, ``-1`` for dropped / missing neighbours (at the end of a row).
        distances: ``(N, k)`` float64 ray distance ``d(X_p, X_neighbour)`` (``inf`` where ``-1``),
            rows sorted ascending. In ``gt`` mode without items: the 3D layout distance.
        key: ``(N, k)`` float64 the quantity the search ranked by (plain: = distances; paper: the
            cluster score ``alpha d(p, q) + (1 - alpha) mean_i d(q, i)``; gt: the 3D layout distance).
        stats: ``mode, k, n_items, iterations, update_rate (list per iteration), distance_evals,
            time_s, mean_distance, median_distance, dropped`` (+ mode-specific entries).
    """

    neighbours: np.ndarray
    distances: np.ndarray
    key: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def k(self) -> int:
        return int(self.neighbours.shape[1])


def check_k(n_items: int, k: int, shrink_k: bool = False, eligible: int | None = None) -> int:
    """Validate ``k`` against the number of items.

    Every item needs ``k`` others: ``N - 1 >= k``. Otherwise raises ``ValueError`` naming ``N``
    and ``k``, or with ``shrink_k=True`` warns and returns ``N - 1`` (``ValueError`` if ``N < 2``).
    """
    k = int(k)
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    avail = n_items - 1 if eligible is None else eligible
    if avail >= k:
        return k
    msg = f"top-k grouping needs at least k + 1 = {k + 1} items, got {n_items} items for k = {k}" + (
        "" if eligible is None else f" (at most {eligible} eligible neighbours per item)"
    )
    if not shrink_k or avail < 1:
        raise ValueError(msg + ("; pass shrink_k=True to use k = N - 1" if avail >= 1 else ""))
    warnings.warn(msg + f"; using k = {avail} (shrink_k=True)", RuntimeWarning, stacklevel=3)
    return avail


def finalize(P: Packed, ids: np.ndarray, key: np.ndarray, max_distance: float | None):
    """Exact float64 distances to the neighbours, rows sorted by distance, far ones dropped.

    Args:
        P: float64 :class:`Packed` items; ids: ``(N, k)`` (-1 = none); key: ``(N, k)`` ranking key.
    Returns:
        ``ids (N, k)`` int64, ``dist (N, k)``, ``key (N, k)``, number dropped by ``max_distance``.
    """
    ids = np.ascontiguousarray(ids, dtype=np.int64)
    dist = K.neighbour_dist(P.D, P.T, ids, P.params)
    dropped = 0
    if max_distance is not None:
        far = (dist > float(max_distance)) & (ids >= 0)
        dropped = int(far.sum())
        dist[far] = np.inf
        ids = np.where(far, -1, ids)
    key = np.where(ids >= 0, key, np.inf)
    order = np.argsort(dist, axis=1, kind="stable")
    take = np.take_along_axis
    return take(ids, order, 1), take(dist, order, 1), take(key, order, 1), dropped


def _summary(dist: np.ndarray) -> dict:
    f = dist[np.isfinite(dist)]
    return {
        "mean_distance": float(f.mean()) if f.size else math.nan,
        "median_distance": float(np.median(f)) if f.size else math.nan,
        "valid_fraction": float(f.size / max(dist.size, 1)),
    }


def nn_descent(
    items,
    k: int = DEFAULT_K,
    mode: str = "plain",
    *,
    n_iters: int = 30,
    delta: float = 0.001,
    max_candidates: int | None = None,
    explore: int = 512,
    similarity_threshold: float = 0.0,
    alpha: float = 0.5,
    diversity_self: bool = False,
    max_distance: float | None = None,
    groups=None,
    shrink_k: bool = False,
    seed: int = 0,
    dtype=np.float32,
    n_threads: int | None = None,
    block_size: int = 8192,
    init: str = "plain",
) -> KnnResult:
    """Top-``k`` grouping of 2.5D items by NN-descent (plus random exploration).

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items ``[d_1 .. d_n, t_cam]`` (numpy or torch).
        k: neighbours per item (paper: 16 on WildHOI, 8 on BEHAVE).
        mode: ``"plain"`` (nearest by direct ray distance) or ``"paper"`` (cluster score and
            viewpoint-diversity rule of the paper's Algorithm 1).
        n_iters: maximum iterations; stops early when the update rate (admitted updates / ``N k``)
            of an iteration falls below ``delta``.
        max_candidates: sample size ``m`` of new and of old candidates per item (forward and
            reverse neighbours together, NN-descent's ``rho k``); default ``k``.
        explore: random comparisons per item and iteration from the second iteration on, as
            all pairs between random blocks of 256 items, with exact lower-bound pruning (0 =
            textbook NN-descent). Needed when the data are many small tight clusters that the
            neighbour-of-neighbour joins alone do not connect (see :mod:`hoi.knn`).
        similarity_threshold: paper mode: ``s``; a candidate ``q`` is rejected if some member ``i``
            has viewpoint difference ``mean |X^_i - X^_q| < s`` (the authors' rule: every point of the
            item, ray directions and camera centre, divided by its own norm; mean over the ``(n + 1) * 3``
            coordinates; see :mod:`hoi.knn` and :func:`hoi.knn.view_differences`). The authors use 0.2.
            0 = off.
        alpha: paper mode: weight of the direct distance in the score (0.5 = the authors' code,
            0 = Algorithm 1 as printed, 1 = plain distance with the diversity rule).
        diversity_self: paper mode: also reject candidates whose viewpoint difference to ``p`` is ``< s``.
        max_distance: drop neighbours with ray distance above this at the end (-1 / inf).
        groups: ``(N,)`` optional labels; items with equal labels are never neighbours (e.g. the
            ``source_index`` of :func:`hoi.items.augment`, or video ids).
        shrink_k: with too few items use ``k = N - 1`` (warning) instead of raising ``ValueError``.
        seed: all random choices (shuffle, initial sets, sampling, exploration) derive from it;
            results are bit-identical for any ``n_threads``.
        dtype: arithmetic of the search (float32 default); returned distances are float64.
        n_threads: numba threads (default: all).
        block_size: items per join block (buffer memory about ``block_size * 1.5 m^2 * 16`` bytes).
        init: paper mode: ``"plain"`` (default) starts the paper rules from the converged plain
            search; ``"random"`` from random sets as Algorithm 1 line 1 (stalls on large data: the
            cluster term locks random clusters into mutually close but wrong sets, see :mod:`hoi.knn`).
            ``stats["iterations"]`` counts both phases, ``stats["update_rate"]`` is the paper phase's.
    Returns:
        :class:`KnnResult`, rows sorted by distance.

    (Over 100 lines with this documentation of its parameters; the code, under 100, is the checks, the two phases
    of :class:`_Search` and the result in the caller's order.)
    """
    if mode not in ("plain", "paper"):
        raise ValueError(f"nn_descent mode must be 'plain' or 'paper' (use gt_neighbours for 'gt'), got {mode!r}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    if init not in ("plain", "random"):
        raise ValueError(f"init must be 'plain' or 'random', got {init!r}")
    if similarity_threshold < 0:
        raise ValueError(f"similarity_threshold must be >= 0, got {similarity_threshold}")
    t0 = time.perf_counter()
    X = as_items(items)
    N = X.shape[0]
    g_all, use_g = _check_groups(groups, N)
    k = check_k(N, k, shrink_k, int(N - np.bincount(g_all).max()) if use_g else None)
    m = int(max_candidates or k)
    if m < 1:
        raise ValueError(f"max_candidates must be >= 1, got {m}")
    # Work on a seeded shuffle: exploration blocks are then random sets whatever the input order.
    perm = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0x6B6E6E])).permutation(N)
    prev = K.set_threads(n_threads)
    try:
        search = _Search(
            pack(X[perm], dtype), np.ascontiguousarray(g_all[perm]), use_g, k, m, explore, block_size, seed
        )
        search.rules(alpha, similarity_threshold, diversity_self)
        ids, dist, flags = K.random_init(search.P.D, search.P.T, search.g, use_g, k, search.P.params, search.seed)
        search.evals += N * k
        rates_plain: list[float] = []
        if mode == "plain" or init == "plain":
            rates_plain = search.iterate("plain", ids, dist, flags, n_iters, 0, delta)
        rates = rates_plain
        n_dedup = 0
        if mode == "paper":
            flags[:] = 1  # every member is new to the paper phase
            if search.sthr > 0:  # the diversity rule holds for the starting clusters too
                P = search.P
                n_dedup = int(K.paper_dedup(P.D, P.T, ids, dist, search.sthr, search.diversity_self, P.params[1]))
            rates = search.iterate("paper", ids, dist, flags, n_iters, len(rates_plain), delta)
        it = len(rates_plain) + (len(rates) if mode == "paper" else 0)
        search.P = None  # free the working-precision copy
        P64 = pack(X[perm], np.float64)
        key = K.cluster_scores(P64.D, P64.T, ids, P64.params, float(alpha)) if mode == "paper" else None
    finally:
        K.set_threads(prev)
    nb_ids, nb_dist, key_s, dropped = finalize(P64, ids, key if key is not None else np.zeros(ids.shape), max_distance)
    # back to the caller's item order
    nb_ids = np.where(nb_ids >= 0, perm[np.maximum(nb_ids, 0)], -1)
    inv = np.empty(N, dtype=np.int64)
    inv[perm] = np.arange(N)
    nb_ids, nb_dist, key_s = nb_ids[inv], nb_dist[inv], key_s[inv]
    if key is None:
        key_s = nb_dist.copy()
    stats = {
        "mode": mode,
        "k": k,
        "n_items": N,
        "iterations": it,
        "update_rate": rates,
        "distance_evals": int(search.evals),
        "explored_pairs": int(search.explored),
        "time_s": time.perf_counter() - t0,
        "dropped": dropped,
        "max_candidates": m,
        "explore": int(search.R * search.S if search.R else 0),
        "seed": int(seed),
    }
    if mode == "paper":
        stats.update(
            alpha=float(alpha),
            similarity_threshold=float(similarity_threshold),
            init=init,
            diversity_dropped_at_start=n_dedup,
            plain_iterations=len(rates_plain) if init == "plain" else 0,
            update_rate_plain=rates_plain if init == "plain" else [],
        )
    stats.update(_summary(nb_dist))
    return KnnResult(nb_ids, nb_dist, key_s, stats)


class _Search:
    """The state of one NN-descent search (:func:`nn_descent`): the packed items ``P`` in the search's shuffled
    order, their groups, the join and exploration buffers, the paper rules' settings and the counters of distance
    evaluations and explored pairs. :meth:`iterate` runs the iterations of one phase on ``ids, dist, flags``."""

    def __init__(self, P, g, use_g: bool, k: int, m: int, explore: int, block_size: int, seed: int):
        N = len(g)
        self.P, self.g, self.use_g, self.k, self.m, self.N = P, g, use_g, k, m, N
        self.nthreads = K.nb.get_num_threads()
        self.seed = int(seed) & 0xFFFFFFFFFFFFFFFF
        maxp = m * (m - 1) // 2 + m * m
        self.B = int(max(1, min(block_size, N, _MAX_BUFFER // maxp)))
        self.buf_a = np.empty(self.B * maxp, dtype=np.int32)
        self.buf_b = np.empty(self.B * maxp, dtype=np.int32)
        self.buf_d = np.empty(self.B * maxp, dtype=np.float64)
        self.counts = np.zeros(self.B, dtype=np.int64)
        # exploration tiles
        self.S = int(max(1, min(_EXPLORE_BLOCK, N, explore)))
        self.nblocks = -(-N // self.S)
        self.R = 0 if explore <= 0 or self.nblocks < 2 else min(self.nblocks - 1, -(-int(explore) // self.S))
        if self.R:
            self.DT, self.TT = P.transposed(_EXPLORE_RAYS)
            self.eslot = self.S * _EXPLORE_SLOT
            self.echunk = max(1, min(self.nblocks, (self.B * maxp) // self.eslot))
            self.ecounts = np.zeros(self.echunk, dtype=np.int64)
        self.evals = self.explored = 0
        self.rules(0.5, 0.0, False)

    def rules(self, alpha: float, similarity_threshold: float, diversity_self: bool) -> None:
        """The paper mode's score weight and viewpoint-diversity rule."""
        self.alpha, self.sthr, self.diversity_self = float(alpha), float(similarity_threshold), bool(diversity_self)

    def iterate(self, phase: str, ids, dist, flags, n_it: int, it0: int, delta: float) -> list[float]:
        """Run up to ``n_it`` iterations with the ``phase`` rules (``plain`` or ``paper``), updating
        ``ids, dist, flags`` in place, until the update rate falls below ``delta``; returns the update rates."""
        P, N, k = self.P, self.N, self.k
        if phase == "paper":
            csum, smax, imax, thr = K.paper_init(P.D, P.T, ids, dist, P.params, self.alpha)
            paper = (csum, smax, imax, np.full((N, _PAPER_MEMO), -1, dtype=np.int32), np.zeros(N, dtype=np.int64))
            self.evals += N * k * (k - 1)
            a_eff = self.alpha
        else:
            thr, paper, a_eff = dist[:, 0].copy(), None, 1.0
        rates: list[float] = []
        for it in range(it0 + 1, it0 + int(n_it) + 1):
            new_c, old_c = K.build_candidates(ids, flags, self.m, self.seed, it, self.nthreads)
            upd = 0
            for v0 in range(0, N, self.B):
                v1 = min(N, v0 + self.B)
                cnt = self.counts[: v1 - v0]
                K.local_join(
                    P.D, P.T, v0, v1, new_c, old_c, thr, a_eff, self.g, self.use_g, P.params,
                    self.buf_a, self.buf_b, self.buf_d, cnt,
                )  # fmt: skip
                self.evals += int(K.join_pair_count(new_c, old_c, v0, v1))
                upd += self._apply(paper, cnt, self.buf_a, self.buf_b, self.buf_d, ids, dist, flags, thr, a_eff)
            if self.R and it >= 2:
                upd += self._explore(it, paper, ids, dist, flags, thr, a_eff)
            rates.append(upd / float(N * k))
            if rates[-1] < delta:
                break
        return rates

    def _apply(self, paper, cnt, ba, bb, bd, ids, dist, flags, thr, a_eff) -> int:
        """Offer a join's or an exploration's candidate pairs to the sets (the plain or the paper rules)."""
        if paper is None:
            return int(K.apply_plain(cnt, ba, bb, bd, ids, dist, flags, thr, self.nthreads))
        csum, smax, imax, memo, mpos = paper
        P = self.P
        u, ne = K.apply_paper(
            cnt, ba, bb, bd, P.D, P.T, self.g, self.use_g, ids, dist, flags, csum, smax, imax, thr, a_eff,
            self.sthr, self.diversity_self, P.params, self.nthreads, memo, mpos,
        )  # fmt: skip
        self.evals += int(ne)
        return int(u)

    def _explore(self, it: int, paper, ids, dist, flags, thr, a_eff) -> int:
        """Random exploration: all pairs between random blocks of items, with exact lower-bound pruning."""
        P, S, nblocks = self.P, self.S, self.nblocks
        r = np.random.default_rng(np.random.SeedSequence([self.seed & 0xFFFFFFFF, 0x6578, it]))
        offsets = (r.choice(nblocks - 1, size=self.R, replace=False) + 1).astype(np.int64)
        upd = 0
        for b0 in range(0, nblocks, self.echunk):
            b1 = min(nblocks, b0 + self.echunk)
            ec = self.ecounts[: b1 - b0]
            n_b = (b1 - b0) * self.eslot
            ba, bb, bd = self.buf_a[:n_b], self.buf_b[:n_b], self.buf_d[:n_b]
            nf = K.explore_tiles(
                self.DT, self.TT, P.D, P.T, P.params, thr, a_eff, self.g, self.use_g, S, offsets, b0, b1, ba, bb, bd, ec
            )
            self.evals += int(nf)
            self.explored += (b1 - b0) * S * S * self.R
            upd += self._apply(paper, ec, ba, bb, bd, ids, dist, flags, thr, a_eff)
        return upd


def paper_offer(
    items,
    p: int,
    members,
    q: int,
    *,
    alpha: float = 0.5,
    similarity_threshold: float = 0.0,
    diversity_self: bool = False,
    dtype=np.float64,
):
    """One decision of the paper rules on cluster ``members`` of item ``p``, by the search's own kernel.

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items; p: the item; members: ``(k,)`` distinct ids of its cluster
            ``N_p``; q: the candidate.
    Returns:
        ``(admitted, members_after (k,), member_scores (k,), score_q)``: member scores
        ``alpha d(p, i) + (1 - alpha) (1/k) sum_{j in N_p} d(i, j)`` before the offer, and the
        candidate's ``alpha d(p, q) + (1 - alpha) (1/k) sum_{i in N_p} d(q, i)`` (nan if ``q`` is
        ``p`` or a member). If admitted, ``q`` took the slot of the worst-scored member.
    """
    X = as_items(items)
    mem = np.asarray(members, dtype=np.int64).ravel()
    k = mem.size
    # item p first, so it is row 0 of a one-cluster problem; other ids shift by one
    P = pack(np.concatenate([X[p : p + 1], X]), dtype)
    ids = (mem + 1).astype(np.int32)[None].copy()
    dist = K.pair_dist(P.D, P.T, np.zeros(k, dtype=np.int64), mem + 1, P.params)[None].copy()
    csum, smax, imax, thr = K.paper_init(P.D, P.T, ids, dist, P.params, float(alpha))
    scores = K.member_scores(dist, csum, ids, float(alpha))[0]
    score_q = float("nan")
    admitted = 0
    if q != p and q not in mem:
        dpq = float(K.pair_dist(P.D, P.T, np.zeros(1, dtype=np.int64), np.array([q + 1]), P.params)[0])
        dqi = K.pair_dist(P.D, P.T, np.full(k, q + 1, dtype=np.int64), mem + 1, P.params)
        score_q = float(alpha * dpq + (1 - alpha) * dqi.sum() / k)
        if alpha * dpq < smax[0]:  # the cheap check apply_paper does before _paper_try
            pad, n, eps2, eps = P.params
            flags = np.zeros((1, k), dtype=np.uint8)
            admitted, _ = K._paper_try(
                0,
                q + 1,
                dpq,
                P.D,
                P.T,
                ids,
                dist,
                flags,
                csum,
                smax,
                imax,
                thr,
                float(alpha),
                float(similarity_threshold),
                bool(diversity_self),
                pad,
                n,
                eps2,
                eps,
                np.empty(k),
            )
    return bool(admitted), ids[0].astype(np.int64) - 1, scores, score_q


def exact_knn(
    items,
    k: int = DEFAULT_K,
    *,
    groups=None,
    max_distance: float | None = None,
    shrink_k: bool = False,
    dtype=np.float64,
) -> KnnResult:
    """Exact plain top-``k`` by brute force (``O(N^2)`` time, ``O(N k)`` memory); same output as :func:`nn_descent`."""
    t0 = time.perf_counter()
    P64 = pack(items, np.float64)
    P = P64 if np.dtype(dtype) == np.float64 else pack(items, dtype)
    N = len(P)
    g, use_g = _check_groups(groups, N)
    k = check_k(N, k, shrink_k, int(N - np.bincount(g).max()) if use_g else None)
    ids, _ = brute_force_knn(P, k, groups=groups)
    nb_ids, nb_dist, _, dropped = finalize(P64, ids, np.zeros(ids.shape), max_distance)
    stats = {
        "mode": "exact",
        "k": k,
        "n_items": N,
        "iterations": 0,
        "update_rate": [],
        "distance_evals": N * (N - 1),
        "time_s": time.perf_counter() - t0,
        "dropped": dropped,
    }
    stats.update(_summary(nb_dist))
    return KnnResult(nb_ids, nb_dist, nb_dist.copy(), stats)
