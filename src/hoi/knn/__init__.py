"""Top-k nearest-neighbour grouping of 2.5D items (paper supplementary, "Top-k Nearest Neighbor Grouping").

Each training frame is a 2.5D item ``X = [d_1 .. d_n, t_cam]`` of shape ``(n + 1, 3)`` (docs/conventions.md).
The grouping gives every item ``k`` neighbours, the other views of (nearly) the same interaction,
by the mean ray-to-ray distance of docs/conventions.md (:func:`hoi.geometry.ray_distance`, computed here by
a vectorised numba kernel that matches it to rounding).

Modes
-----
``plain``
    NN-descent (Dong et al. 2011) on the direct distance ``d(p, q)``: random initial neighbour
    sets; per iteration, sampled new/old candidate lists over neighbours and reverse neighbours
    (``max_candidates`` each, the ``rho k`` sampling); local joins of new-new and new-old pairs;
    a candidate enters a list when it is closer than the current worst member (max-heap). Stops
    after ``n_iters`` or when the update rate (admitted updates / ``N k``) drops below
    ``delta``.
``paper``
    The same search, with the two rules of Algorithm 1:

    1. *Cluster score.* A member or candidate ``x`` of the cluster ``N_p`` of item ``p`` is scored
       ``alpha d(p, x) + (1 - alpha) (1/k) sum_{i in N_p} d(x, i)`` (``alpha = 0.5``: the authors'
       code; ``alpha = 0``: Algorithm 1 as printed, lines 9-11, where ``d(x, x) = 0`` is part of a
       member's sum). ``q`` replaces the worst-scored member ``i_max`` when its score is smaller.
    2. *Viewpoint diversity.* The authors' rule (``KNN_grouping.py``, ``kps3d_distance`` and ``step``):
       every one of the ``n + 1`` points of an item (the ``n`` ray directions and the camera centre)
       is divided by its own Euclidean norm (a zero point stays zero), and the viewpoint difference
       of two items is the mean of ``|X^_i - X^_q|`` over all ``(n + 1) * 3`` coordinates
       (:func:`view_differences`). ``q`` is admitted only if ``min_{i in N_p}`` of that difference is
       at least ``similarity_threshold`` (the authors admit ``> 0.2``; we reject ``< s``): a
       near-duplicate view of a member already in the cluster is rejected. 0 disables the rule;
       ``diversity_self=True`` also rejects near-duplicates of ``p`` itself.
       This departs from our reading of Algorithm 1 line 12 (``s_max < s`` with ``s_max = max_{i in
       N_p} ||X_i - X_q||``, read as "the most similar member not too similar", i.e. a threshold on
       the Frobenius norm of the ``(n + 1, 3)`` difference, unit directions and camera centre in
       metres mixed). Why: the authors' code is what produced the paper's numbers (their main uses
       0.2); the measure is unit-free (normalised points, so neither the camera distance nor the
       scene scale sets it: 3 m -> 4 m along one direction gives ~0.017); and it reads as an angle:
       a camera turned by ``theta`` about the vertical axis through the body gives about ``0.8
       sin(theta / 2)``, so 0.2 asks for ~29 degrees of azimuth between members (roughly 20-35
       degrees for typical turns; a roll about the viewing axis counts for much less). The
       authors' items hold the depth-1 image points in the body frame (``t_cam + d_i / (d_i . z)``)
       where ours hold unit directions ``d_i``; both rotate with the camera, so the two measures agree
       for turned views (to ~1e-3 on synthetic layouts) and differ slightly for other camera moves.

    Start (``init``). Algorithm 1 starts from random sets. From random sets the cluster term
    locks clusters into mutually close but wrong sets on large data (measured on the benchmark's
    data at 50k items: purity 0.30, mean neighbour distance 0.051 m, vs 1.00 and 0.018 m from the
    warm start), so by default (``init="plain"``) the paper rules start from the converged plain
    search; ``init="random"`` is Algorithm 1 as printed. Members of the starting clusters that
    break the diversity rule are dropped first (their slots are refilled by the search or stay
    -1), so every final cluster satisfies it.

    Exactness shortcuts (they change no decision): a candidate is only scored if ``alpha d(p, q) <
    max score``; the cluster sum is accumulated with an early exit (distances are >= 0); a candidate
    rejected by an unchanged cluster is remembered and not rescored. Cluster sums are kept per
    member and updated on each replacement.
``gt``
    Synthetic world only (:func:`gt_neighbours`): the ``k`` frames of the same archetype in
    *other* videos, ranked by the true 3D layout distance (mean keypoint distance).

Exploration (both NN-descent modes)
-----------------------------------
Neighbour-of-neighbour joins cannot discover a cluster that no list points into, and with many
small tight clusters (an interaction seen from many cameras) the graph quickly becomes
"camera-local" and stalls: on the benchmark's data, textbook NN-descent reaches recall@16 ~0.9 at
50k items but ~0.4-0.7 at 200k. So every iteration after the first also compares each item with
``explore`` random items: all pairs between random blocks of ``min(256, explore)`` (shuffled)
items, cache-friendly and vectorised across items, with an exact lower bound (the skew distances
of the first 8 rays) that skips the full distance for pairs that cannot enter either list. An
item meets ``2 explore`` random items per iteration; a tight cluster of ``c`` items among ``N`` is
found by most items within a few iterations while ``2 explore * iterations >> N / c``.
``explore=0`` gives textbook NN-descent.

Degenerate metric
-----------------
Two items whose cameras are at the same point of the body frame have distance 0 whatever they
show (all their rays meet at the camera centre). Near-identical frames of one video, and an item
and its permuted copy (:func:`hoi.items.augment`), are therefore each other's nearest neighbours. Pass
``groups`` (e.g. ``source_index``, or video ids to force other-video neighbours) to exclude them.

Other rules
-----------
- Defaults from the paper: ``k = 16`` (:data:`DEFAULT_K`), 8 on BEHAVE (:data:`DEFAULT_K_BEHAVE`).
- ``max_distance``: neighbours farther than this are dropped at the end (id -1, distance inf,
  at the end of the row).
- Too few items (``N - 1 < k``): ``ValueError`` naming ``N`` and ``k``; ``shrink_k=True`` uses
  ``k = N - 1`` with a ``RuntimeWarning``.
- Reproducible: every random choice derives from ``seed`` through counter-based hashing, so the
  result is bit-identical for a seed on a machine, whatever the number of threads.
- Memory is ``O(N (k + m))`` plus fixed-size buffers (joins in blocks of items, exploration in
  tiles); nothing is ``O(N^2)``.

API
---
::

    nn_descent(items (N, n+1, 3), k=16, mode="plain"|"paper", *, n_iters=30, delta=0.001,
               max_candidates=None, explore=512, similarity_threshold=0.0, alpha=0.5,
               diversity_self=False, max_distance=None, groups=None, shrink_k=False, seed=0,
               dtype=np.float32, n_threads=None, init="plain") -> KnnResult
    gt_neighbours(layouts (N, n, 3), archetype (N,), video (N,), k=16, *, items=None,
                  max_distance=None, shrink_k=False) -> KnnResult
    exact_knn(items, k=16, *, groups=None, max_distance=None, shrink_k=False) -> KnnResult
    paper_offer(items, p, members (k,), q, *, alpha=0.5, similarity_threshold=0.0)
        -> (admitted, members_after (k,), member_scores (k,), score_q)
    KnnResult: neighbours (N, k) int64, distances (N, k) float64, key (N, k), stats dict
    grouping_stats(neighbours (N, k), archetype (N,), video (N,)) -> dict
    pair_distances(items, i (M,), j (M,)) -> (M,); cross_distances(A, B) -> (NA, NB)
    view_differences(items, i (M,), j (M,)) -> (M,)  (the diversity rule's measure)
    brute_force_knn(items, k, queries=None, groups=None) -> ids (Q, k), dist (Q, k)
    pack(items, dtype) -> Packed; synthetic_items(N, ...) -> SyntheticItems
"""

from hoi.knn.descent import (
    DEFAULT_K,
    DEFAULT_K_BEHAVE,
    MODES,
    KnnResult,
    check_k,
    exact_knn,
    nn_descent,
    paper_offer,
)
from hoi.knn.distance import Packed, brute_force_knn, cross_distances, pack, pair_distances, view_differences
from hoi.knn.gt import grouping_stats, gt_neighbours, layout_distance
from hoi.knn.synthetic import SyntheticItems, synthetic_items

__all__ = [
    "DEFAULT_K",
    "DEFAULT_K_BEHAVE",
    "MODES",
    "KnnResult",
    "Packed",
    "SyntheticItems",
    "brute_force_knn",
    "check_k",
    "cross_distances",
    "exact_knn",
    "grouping_stats",
    "gt_neighbours",
    "layout_distance",
    "nn_descent",
    "paper_offer",
    "pack",
    "pair_distances",
    "synthetic_items",
    "view_differences",
]
