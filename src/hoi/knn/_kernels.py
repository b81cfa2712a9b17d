"""Numba kernels of :mod:`hoi.knn`: the packed ray distance, brute force top-k and the NN-descent steps.

Packed items (see :func:`hoi.knn.distance.pack`): ``D (N, 3, npad)`` ray directions stored
structure-of-arrays (``D[i, c, j]`` = component ``c`` of ray ``j``), zero-padded to ``npad``
(a multiple of 8) so the keypoint loop vectorises without a remainder, and ``T (N, 3)``
camera centres. ``pad (npad,)`` is 0 for real keypoints and 1 for padding. A padded ray has
``d = 0`` so it adds exactly 0 to the skew-line sum.

All random choices come from a counter-based hash (splitmix64) of ``(seed, stream, a, b)``, so
results do not depend on the number of threads or on scheduling.

Parallel sections either write disjoint rows (``prange`` over items) or partition the targets of
updates by ``target % n_threads`` (each thread scans all updates and applies only its own), and the
updates of one target are applied in a fixed order: the outcome is bit-identical for any
thread count.

Every kernel with a ``prange`` is compiled twice (:func:`_threaded`): parallel, and serial (``prange`` as
``range``), and a call takes the serial one where numba runs one thread (a job of ``threads: 1``, the default). Its
first compile, on a fresh checkout, takes half the time: the KNN job of the default world's cello spent 42 s
(37 s of it compiling) parallel and 23 s serial, with the same neighbours byte for byte.
"""

from __future__ import annotations

import functools
import types

import numba as nb
import numpy as np
from numba import njit, prange

# Vectorising the keypoint reduction needs reassociation; no nnan/ninf/afn (inputs are finite and
# no approximate sqrt/div is wanted).
_FM = {"reassoc", "contract", "nsz"}

_U64 = np.uint64
_GOLD = np.uint64(0x9E3779B97F4A7C15)


def _threaded(**options):
    """``njit(parallel=True, **options)`` for a kernel with a ``prange``, and the same kernel serial.

    The serial one is compiled from a copy of the function under the name ``<name>_serial``, so the two have their
    own cache files (numba's cache index tells a function's compilations apart by signature, not by options).
    Calls run the parallel one where numba runs more than one thread (:func:`set_threads`), else the serial one:
    the same arithmetic (the module's kernels are bit-identical for any thread count), without the parallel
    compile, which takes twice as long, or the threading layer's start. ``.parallel`` and ``.serial`` are the two
    dispatchers.
    """

    def wrap(f):
        parallel = njit(parallel=True, **options)(f)
        copy = types.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__, f.__closure__)
        copy.__qualname__ = f"{f.__qualname__}_serial"
        serial = njit(**options)(copy)

        @functools.wraps(f)
        def call(*args):
            return (call.parallel if nb.get_num_threads() > 1 else call.serial)(*args)

        call.parallel, call.serial = parallel, serial
        return call

    return wrap


# --------------------------------------------------------------------------- randomness
@njit(cache=True, error_model="numpy")
def _mix(x):
    x = (x ^ (x >> _U64(30))) * _U64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> _U64(27))) * _U64(0x94D049BB133111EB)
    return x ^ (x >> _U64(31))


@njit(cache=True, error_model="numpy")
def _hash4(seed, s, a, b):
    x = _mix(_U64(seed) * _GOLD + _U64(s))
    x = _mix(x ^ (_U64(a) * _GOLD))
    return _mix(x ^ (_U64(b) + _GOLD))


@njit(cache=True, error_model="numpy")
def _uniform(seed, s, a, b):
    """A float in [0, 1) from the hash of ``(seed, s, a, b)``."""
    return np.float64(_hash4(seed, s, a, b) >> _U64(11)) * (1.0 / 9007199254740992.0)


# --------------------------------------------------------------------------- distance
@njit(fastmath=_FM, cache=True, error_model="numpy")
def _skew_sum(DA, TA, a, DB, TB, b, pad, eps2):
    """Sum over rays of ``|dt . c| / sqrt(max(|c|^2, eps2))`` (``c = d_a x d_b``) and the count of real rays with
    ``|c|^2 <= eps2`` (in the dtype of ``DA``; ``eps2`` has that dtype)."""
    npad = DA.shape[2]
    tx = TA[a, 0] - TB[b, 0]
    ty = TA[a, 1] - TB[b, 1]
    tz = TA[a, 2] - TB[b, 2]
    zero = eps2 - eps2
    one = eps2 / eps2
    s = zero
    bad = zero
    for i in range(npad):
        ax = DA[a, 0, i]
        ay = DA[a, 1, i]
        az = DA[a, 2, i]
        bx = DB[b, 0, i]
        by = DB[b, 1, i]
        bz = DB[b, 2, i]
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        cn2 = cx * cx + cy * cy + cz * cz
        s += np.abs(tx * cx + ty * cy + tz * cz) / np.sqrt(max(cn2, eps2))
        bad += one if cn2 + pad[i] <= eps2 else zero
    return s, bad


@njit(cache=True, error_model="numpy")
def _exact_sum(DA, TA, a, DB, TB, b, n, eps):
    """The branchy reference (as :func:`hoi.geometry.ray_distance`): skew distance or the parallel fallback."""
    tx = TA[a, 0] - TB[b, 0]
    ty = TA[a, 1] - TB[b, 1]
    tz = TA[a, 2] - TB[b, 2]
    s = 0.0
    for i in range(n):
        ax = DA[a, 0, i]
        ay = DA[a, 1, i]
        az = DA[a, 2, i]
        bx = DB[b, 0, i]
        by = DB[b, 1, i]
        bz = DB[b, 2, i]
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        cn = np.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > eps:
            s += abs(tx * cx + ty * cy + tz * cz) / cn
        else:
            # |(t_b - t_a) x d_a| = |dt x d_a|
            px = ty * az - tz * ay
            py = tz * ax - tx * az
            pz = tx * ay - ty * ax
            s += np.sqrt(px * px + py * py + pz * pz)
    return s


# The mean ray distance of a pair is computed at every call site as
#     s, bad = _skew_sum(DA, TA, a, DB, TB, b, pad, eps2)
#     d = s / n if bad == 0 else _exact_sum(DA, TA, a, DB, TB, b, n, eps) / n
# (the exact branchy pass only when a real ray pair is within rounding of the parallel switch).
# It is written out rather than wrapped: a numba function boundary that LLVM does not inline costs
# array reference counting on every call (~3x the distance itself); _skew_sum alone is always inlined.
# ``P = (pad, n, eps2, eps)`` (see hoi.knn.distance.pack) is unpacked once per kernel, outside loops.


@_threaded(cache=True, error_model="numpy")
def pair_dist(D, T, ia, ib, P):
    """``(M,)`` float64 distances of the pairs ``(ia[m], ib[m])``."""
    pad, n, eps2, eps = P
    out = np.empty(ia.shape[0], dtype=np.float64)
    for m in prange(ia.shape[0]):
        a = ia[m]
        b = ib[m]
        s, bad = _skew_sum(D, T, a, D, T, b, pad, eps2)
        out[m] = np.float64(s) / n if bad == 0 else _exact_sum(D, T, a, D, T, b, n, eps) / n
    return out


@_threaded(cache=True, error_model="numpy")
def cross_dist(DA, TA, DB, TB, P):
    """``(NA, NB)`` float64 distance matrix (rows parallel)."""
    pad, n, eps2, eps = P
    out = np.empty((DA.shape[0], DB.shape[0]), dtype=np.float64)
    for i in prange(DA.shape[0]):
        for j in range(DB.shape[0]):
            s, bad = _skew_sum(DA, TA, i, DB, TB, j, pad, eps2)
            out[i, j] = np.float64(s) / n if bad == 0 else _exact_sum(DA, TA, i, DB, TB, j, n, eps) / n
    return out


@njit(fastmath=_FM, cache=True, error_model="numpy")
def _view_diff(D, T, a, b, n):
    """Viewpoint difference of two packed items, the authors' ``kps3d_distance``: each of the ``n + 1``
    3D points (the ``n`` ray directions and the camera centre) divided by its own Euclidean norm, then the
    mean of ``|x_a - x_b|`` over all ``(n + 1) * 3`` coordinates. A zero point stays zero (so a padded ray
    adds 0; the sum runs over all ``npad`` rays for vectorisation and is divided by the real count)."""
    tiny = 1e-300
    s = 0.0
    for i in range(D.shape[2]):
        ax = np.float64(D[a, 0, i])
        ay = np.float64(D[a, 1, i])
        az = np.float64(D[a, 2, i])
        bx = np.float64(D[b, 0, i])
        by = np.float64(D[b, 1, i])
        bz = np.float64(D[b, 2, i])
        ia = 1.0 / np.sqrt(max(ax * ax + ay * ay + az * az, tiny))
        ib = 1.0 / np.sqrt(max(bx * bx + by * by + bz * bz, tiny))
        s += abs(ax * ia - bx * ib) + abs(ay * ia - by * ib) + abs(az * ia - bz * ib)
    ax = np.float64(T[a, 0])
    ay = np.float64(T[a, 1])
    az = np.float64(T[a, 2])
    bx = np.float64(T[b, 0])
    by = np.float64(T[b, 1])
    bz = np.float64(T[b, 2])
    ia = 1.0 / np.sqrt(max(ax * ax + ay * ay + az * az, tiny))
    ib = 1.0 / np.sqrt(max(bx * bx + by * by + bz * bz, tiny))
    s += abs(ax * ia - bx * ib) + abs(ay * ia - by * ib) + abs(az * ia - bz * ib)
    return s / (3.0 * (n + 1))


@_threaded(cache=True, error_model="numpy")
def pair_view_diff(D, T, ia, ib, n):
    """``(M,)`` float64 viewpoint differences (:func:`_view_diff`) of the pairs ``(ia[m], ib[m])``."""
    out = np.empty(ia.shape[0], dtype=np.float64)
    for m in prange(ia.shape[0]):
        out[m] = _view_diff(D, T, ia[m], ib[m], n)
    return out


# --------------------------------------------------------------------------- heaps
# Heaps are rows ``r`` of 2D arrays, passed whole with the row index: taking a row view (``dist[r]``)
# inside a hot loop costs a reference-counted array object per call.
@njit(cache=True, error_model="numpy")
def _sift_down(dist, ids, flags, r, i0, d, j, f):
    """Put ``(d, j, f)`` at position ``i0`` of max-heap row ``r`` and sift it down."""
    k = dist.shape[1]
    i = i0
    while True:
        l = 2 * i + 1
        if l >= k:
            break
        c = l
        if l + 1 < k and dist[r, l + 1] > dist[r, l]:
            c = l + 1
        if dist[r, c] > d:
            dist[r, i] = dist[r, c]
            ids[r, i] = ids[r, c]
            flags[r, i] = flags[r, c]
            i = c
        else:
            break
    dist[r, i] = d
    ids[r, i] = j
    flags[r, i] = f


@njit(cache=True, error_model="numpy")
def _heap_push(dist, ids, flags, r, d, j, f):
    """Push ``j`` at distance ``d`` into max-heap row ``r`` if closer than its root and absent. 1 if pushed."""
    if not d < dist[r, 0]:
        return 0
    for x in range(ids.shape[1]):
        if ids[r, x] == j:
            return 0
    _sift_down(dist, ids, flags, r, 0, d, j, f)
    return 1


@njit(cache=True, error_model="numpy")
def _prio_push(prio, ids, r, p, j):
    """Row ``r`` keeps the ``m`` smallest-priority distinct ids (max-heap on priority)."""
    if not p < prio[r, 0]:
        return
    m = prio.shape[1]
    for x in range(m):
        if ids[r, x] == j:
            return
    i = 0
    while True:
        l = 2 * i + 1
        if l >= m:
            break
        c = l
        if l + 1 < m and prio[r, l + 1] > prio[r, l]:
            c = l + 1
        if prio[r, c] > p:
            prio[r, i] = prio[r, c]
            ids[r, i] = ids[r, c]
            i = c
        else:
            break
    prio[r, i] = p
    ids[r, i] = j


# --------------------------------------------------------------------------- brute force
@_threaded(cache=True, error_model="numpy")
def brute_topk(DQ, TQ, qself, gq, D, T, g, use_group, k, P, qblock, dblock):
    """Exact top-``k`` of every query among all database items, tiled for cache reuse.

    ``qself (Q,)``: database index of the query itself (excluded) or -1; ``gq (Q,)``, ``g (N,)``:
    group ids (same group excluded when ``use_group``). Returns ``ids (Q, k)`` int64 (-1 when fewer
    eligible items) and ``dist (Q, k)`` float64, sorted ascending.
    """
    pad, n, eps2, eps = P
    Q = DQ.shape[0]
    N = D.shape[0]
    ids = np.full((Q, k), -1, dtype=np.int64)
    dist = np.full((Q, k), np.inf, dtype=np.float64)
    flags = np.zeros((Q, k), dtype=np.uint8)
    nqb = (Q + qblock - 1) // qblock
    for qb in prange(nqb):
        q0 = qb * qblock
        q1 = min(Q, q0 + qblock)
        for d0 in range(0, N, dblock):
            d1 = min(N, d0 + dblock)
            for q in range(q0, q1):
                qs = qself[q]
                gg = gq[q]
                for j in range(d0, d1):
                    if j == qs or (use_group and g[j] == gg):
                        continue
                    s, bad = _skew_sum(DQ, TQ, q, D, T, j, pad, eps2)
                    d = np.float64(s) / n if bad == 0 else _exact_sum(DQ, TQ, q, D, T, j, n, eps) / n
                    if d < dist[q, 0]:
                        _heap_push(dist, ids, flags, q, d, j, 0)
    for q in prange(Q):
        o = np.argsort(dist[q])
        dist[q] = dist[q][o]
        ids[q] = ids[q][o]
    return ids, dist


# --------------------------------------------------------------------------- NN-descent
@_threaded(cache=True, error_model="numpy")
def random_init(D, T, g, use_group, k, P, seed):
    """Random initial neighbour sets: ``k`` distinct items ``!= i`` (and of another group).

    Returns ``ids (N, k)`` int32 (-1 where no eligible item was found in ``64 k`` draws), ``dist
    (N, k)`` float64 as max-heaps, ``flags (N, k)`` uint8 (1 = new).
    """
    pad, n, eps2, eps = P
    N = D.shape[0]
    ids = np.full((N, k), -1, dtype=np.int32)
    dist = np.full((N, k), np.inf, dtype=np.float64)
    flags = np.zeros((N, k), dtype=np.uint8)
    for i in prange(N):
        got = 0
        for a in range(64 * k):
            if got >= k:
                break
            j = np.int64(_hash4(seed, 1, i, a) % _U64(N))
            if j == i or (use_group and g[j] == g[i]):
                continue
            dup = False
            for x in range(got):
                if ids[i, x] == j:
                    dup = True
                    break
            if dup:
                continue
            s, bad = _skew_sum(D, T, i, D, T, j, pad, eps2)
            ids[i, got] = j
            dist[i, got] = np.float64(s) / n if bad == 0 else _exact_sum(D, T, i, D, T, j, n, eps) / n
            flags[i, got] = 1
            got += 1
        # heapify (empty slots are +inf, so they end up at the root and are replaced first)
        for h in range(k // 2 - 1, -1, -1):
            _sift_down(dist, ids, flags, i, h, dist[i, h], ids[i, h], flags[i, h])
    return ids, dist, flags


@_threaded(cache=True, error_model="numpy")
def build_candidates(ids, flags, m, seed, it, nthreads):
    """Sampled new/old candidate lists over neighbours and reverse neighbours (Dong et al. 2011).

    Every edge ``i -> u`` (forward for ``i``, reverse for ``u``) gets a hashed random priority; each
    item keeps the ``m`` lowest-priority ids of its new and of its old edges (forward and reverse
    together: NN-descent's sampling). Sampled forward new edges are then marked old.
    Returns ``new_c, old_c (N, m)`` int32 (-1 padded).
    """
    N, k = ids.shape
    new_c = np.full((N, m), -1, dtype=np.int32)
    old_c = np.full((N, m), -1, dtype=np.int32)
    new_p = np.full((N, m), np.inf, dtype=np.float64)
    old_p = np.full((N, m), np.inf, dtype=np.float64)
    for t in prange(nthreads):
        for i in range(N):
            mine = i % nthreads == t
            for j in range(k):
                u = ids[i, j]
                if u < 0:
                    continue
                theirs = u % nthreads == t
                if not (mine or theirs):
                    continue
                r = _uniform(seed, 2 + 2 * it, i, j)
                if flags[i, j]:
                    if mine:
                        _prio_push(new_p, new_c, i, r, u)
                    if theirs:
                        _prio_push(new_p, new_c, u, r, i)
                else:
                    if mine:
                        _prio_push(old_p, old_c, i, r, u)
                    if theirs:
                        _prio_push(old_p, old_c, u, r, i)
    for i in prange(N):
        for j in range(k):
            if flags[i, j]:
                u = ids[i, j]
                for x in range(m):
                    if new_c[i, x] == u:
                        flags[i, j] = 0
                        break
    return new_c, old_c


@_threaded(cache=True, error_model="numpy")
def local_join(D, T, v0, v1, new_c, old_c, thr, alpha, g, use_group, P, buf_a, buf_b, buf_d, counts):
    """Local join of items ``v0 .. v1``: all new-new and new-old candidate pairs of each item.

    A pair ``(a, b)`` at distance ``d`` is buffered when ``alpha d < thr[a]`` or ``< thr[b]``
    (``thr`` = each item's current admission bound; read-only here, so the join is deterministic).
    Item ``v``'s pairs go at ``(v - v0) * maxp`` of the buffers, their number in ``counts[v - v0]``.
    """
    pad, n, eps2, eps = P
    m = new_c.shape[1]
    maxp = buf_a.shape[0] // counts.shape[0]
    for v in prange(v0, v1):
        vl = v - v0
        base = vl * maxp
        c = 0
        for i in range(m):
            a = new_c[v, i]
            if a < 0:
                continue
            ta = thr[a]
            ga = g[a]
            for j in range(i + 1, m + m):
                b = new_c[v, j] if j < m else old_c[v, j - m]
                if b < 0 or b == a or (use_group and g[b] == ga):
                    continue
                s, bad = _skew_sum(D, T, a, D, T, b, pad, eps2)
                d = np.float64(s) / n if bad == 0 else _exact_sum(D, T, a, D, T, b, n, eps) / n
                ad = alpha * d
                if ad < ta or ad < thr[b]:
                    buf_a[base + c] = a
                    buf_b[base + c] = b
                    buf_d[base + c] = d
                    c += 1
        counts[vl] = c


@njit(cache=True, error_model="numpy")
def join_pair_count(new_c, old_c, v0, v1):
    """Number of candidate pairs (distance evaluations, upper bound) of the join of items ``v0 .. v1``."""
    m = new_c.shape[1]
    tot = 0
    for v in range(v0, v1):
        a_n = 0
        o_n = 0
        for i in range(m):
            if new_c[v, i] >= 0:
                a_n += 1
            if old_c[v, i] >= 0:
                o_n += 1
        tot += a_n * (a_n - 1) // 2 + a_n * o_n
    return tot


@_threaded(cache=True, error_model="numpy")
def apply_plain(counts, buf_a, buf_b, buf_d, ids, dist, flags, thr, nthreads):
    """Push buffered pairs into both items' heaps (targets partitioned by thread). Returns #updates."""
    nb_ = counts.shape[0]
    maxp = buf_a.shape[0] // nb_
    upd = np.zeros(nthreads, dtype=np.int64)
    for t in prange(nthreads):
        u = 0
        for vl in range(nb_):
            base = vl * maxp
            for e in range(counts[vl]):
                a = buf_a[base + e]
                b = buf_b[base + e]
                d = buf_d[base + e]
                if a % nthreads == t and d < thr[a]:  # thr[a] == dist[a, 0], but a smaller array
                    if _heap_push(dist, ids, flags, a, d, b, 1):
                        u += 1
                        thr[a] = dist[a, 0]
                if b % nthreads == t and d < thr[b]:
                    if _heap_push(dist, ids, flags, b, d, a, 1):
                        u += 1
                        thr[b] = dist[b, 0]
        upd[t] = u
    return upd.sum()


# --------------------------------------------------------------------------- exploration
@njit(fastmath=_FM, cache=True, error_model="numpy")
def _partial_sums(DT, TT, a, b0, nbb, part, eps2, thr, scale):
    """``part[j]`` = a lower bound of the sum over all rays of the ray distances of ``a`` and ``b0 + j``.

    The bound is the sum of the skew-line distances over the first ``L`` rays (the other terms are
    >= 0). ``DT (3, L, N)``, ``TT (3, N)``: the first rays and the centres, item-contiguous, so the loop over
    ``j`` vectorises. Rays with ``|c|^2 <= eps2`` (near-parallel or padding, where the exact term is
    the parallel fallback) contribute 0. Then ``part[j]`` becomes the margin ``scale * bound -
    max(thr[a], thr[b0 + j])`` (``scale = alpha / n``): only pairs with a negative margin can enter a list.
    """
    zero = eps2 - eps2
    for j in range(nbb):
        part[j] = zero
    tax = TT[0, a]
    tay = TT[1, a]
    taz = TT[2, a]
    # 1D views indexed from 0: the vectoriser then needs no negative-index handling (~3x faster)
    tbx = TT[0, b0 : b0 + nbb]
    tby = TT[1, b0 : b0 + nbb]
    tbz = TT[2, b0 : b0 + nbb]
    for r in range(DT.shape[1]):
        ax = DT[0, r, a]
        ay = DT[1, r, a]
        az = DT[2, r, a]
        X = DT[0, r, b0 : b0 + nbb]
        Y = DT[1, r, b0 : b0 + nbb]
        Z = DT[2, r, b0 : b0 + nbb]
        for j in range(nbb):
            bx = X[j]
            by = Y[j]
            bz = Z[j]
            tx = tax - tbx[j]
            ty = tay - tby[j]
            tz = taz - tbz[j]
            cx = ay * bz - az * by
            cy = az * bx - ax * bz
            cz = ax * by - ay * bx
            cn2 = cx * cx + cy * cy + cz * cz
            term = np.abs(tx * cx + ty * cy + tz * cz) / np.sqrt(max(cn2, eps2))
            part[j] += term if cn2 > eps2 else zero
    # margin: scale * bound - max(thr[a], thr[b]); the pair can matter only where it is negative
    ta = thr[a]
    tb = thr[b0 : b0 + nbb]
    for j in range(nbb):
        part[j] = scale * part[j] - max(ta, tb[j])


@_threaded(cache=True, error_model="numpy")
def explore_tiles(DT, TT, D, T, P, thr, alpha, g, use_group, S, offsets, blk0, blk1, buf_a, buf_b, buf_d, counts):
    """Random exploration: every item of block ``bi`` against every item of blocks ``bi + offsets[r]``.

    Blocks are ``S`` consecutive (internally shuffled) items. A pair is skipped when the lower bound
    ``alpha * (partial sum over the first rays) / n`` already reaches ``max(thr[a], thr[b])`` (exact
    pruning); otherwise its full distance is computed and it is buffered like a join pair if
    ``alpha d < thr[a]`` or ``< thr[b]``. Block ``bi``'s pairs go at ``(bi - blk0) * slot``; pairs
    beyond a slot's capacity are dropped (returned count). Returns the number of full distances.
    """
    pad, n, eps2, eps = P
    N = D.shape[0]
    nblocks = (N + S - 1) // S
    R = offsets.shape[0]
    slot = buf_a.shape[0] // counts.shape[0]
    nfull = np.zeros(blk1 - blk0, dtype=np.int64)
    scale = alpha / n
    for bi in prange(blk0, blk1):
        part = np.empty(S, dtype=DT.dtype)
        base = (bi - blk0) * slot
        c = 0
        nf = 0
        a0 = bi * S
        a1 = min(N, a0 + S)
        for r in range(R):
            bj = (bi + offsets[r]) % nblocks
            if bj == bi:
                continue
            b0 = bj * S
            nbb = min(N, b0 + S) - b0
            for a in range(a0, a1):
                _partial_sums(DT, TT, a, b0, nbb, part, eps2, thr, scale)
                ta = thr[a]
                ga = g[a]
                for j in range(nbb):
                    if part[j] >= 0:
                        continue
                    b = b0 + j
                    tb = thr[b]
                    if use_group and g[b] == ga:
                        continue
                    s, bad = _skew_sum(D, T, a, D, T, b, pad, eps2)
                    d = np.float64(s) / n if bad == 0 else _exact_sum(D, T, a, D, T, b, n, eps) / n
                    nf += 1
                    ad = alpha * d
                    if (ad < ta or ad < tb) and c < slot:
                        buf_a[base + c] = a
                        buf_b[base + c] = b
                        buf_d[base + c] = d
                        c += 1
        counts[bi - blk0] = c
        nfull[bi - blk0] = nf
    return nfull.sum()


# --------------------------------------------------------------------------- paper mode
@njit(cache=True, error_model="numpy")
def _member_score(p, j, dist, csum, ids, alpha, k):
    """Score of member slot ``j`` of cluster ``p``: ``alpha d(p, i) + (1 - alpha) (1/k) sum_{l in N_p} d(i, l)``
    (``csum[p, j]`` holds the sum; ``d(i, i) = 0`` is part of it, as in Algorithm 1); inf for an empty slot."""
    if ids[p, j] < 0:
        return np.inf
    return alpha * dist[p, j] + (1.0 - alpha) * csum[p, j] / k


@njit(cache=True, error_model="numpy")
def member_scores(dist, csum, ids, alpha):
    """``(N, k)`` scores of all member slots (see :func:`_member_score`)."""
    N, k = ids.shape
    out = np.empty((N, k), dtype=np.float64)
    for p in range(N):
        for j in range(k):
            out[p, j] = _member_score(p, j, dist, csum, ids, alpha, k)
    return out


@njit(cache=True, error_model="numpy")
def _paper_refresh(p, dist, csum, ids, smax, imax, thr, alpha, k):
    """Recompute the worst member (largest score) of cluster ``p`` and its admission bound ``thr[p]``."""
    best = -1.0
    bi = 0
    for j in range(k):
        sc = _member_score(p, j, dist, csum, ids, alpha, k)
        if sc > best:
            best = sc
            bi = j
    smax[p] = best
    imax[p] = bi
    thr[p] = best if alpha > 0 else np.inf


@_threaded(cache=True, error_model="numpy")
def paper_dedup(D, T, ids, dist, sthr, div_self, n):
    """Enforce the diversity rule on starting clusters: scanning members by increasing distance, drop
    (id -1, dist inf) every member with viewpoint difference (:func:`_view_diff`) ``< sthr`` to a kept one
    (or to ``p`` when ``div_self``). Returns the number dropped."""
    N, k = ids.shape
    dropped = np.zeros(N, dtype=np.int64)
    for p in prange(N):
        order = np.argsort(dist[p])
        kept = np.empty(k, dtype=np.int64)
        nk = 0
        for oi in range(k):
            j = order[oi]
            x = ids[p, j]
            if x < 0:
                continue
            ok = not (div_self and _view_diff(D, T, p, x, n) < sthr)
            for t in range(nk):
                if not ok:
                    break
                if _view_diff(D, T, kept[t], x, n) < sthr:
                    ok = False
            if ok:
                kept[nk] = x
                nk += 1
            else:
                ids[p, j] = -1
                dist[p, j] = np.inf
                dropped[p] += 1
    return dropped.sum()


@_threaded(cache=True, error_model="numpy")
def paper_init(D, T, ids, dist, P, alpha):
    """Cluster sums ``csum[p, j] = sum_{i in N_p} d(X_{ids[p, j]}, X_i)``, worst member and bound of each cluster."""
    pad, n, eps2, eps = P
    N, k = ids.shape
    csum = np.zeros((N, k), dtype=np.float64)
    smax = np.empty(N, dtype=np.float64)
    imax = np.empty(N, dtype=np.int64)
    thr = np.empty(N, dtype=np.float64)
    for p in prange(N):
        for j in range(k):
            a = ids[p, j]
            if a < 0:
                continue
            acc = 0.0
            for i in range(k):
                b = ids[p, i]
                if b < 0 or i == j:
                    continue
                s, bad = _skew_sum(D, T, a, D, T, b, pad, eps2)
                acc += np.float64(s) / n if bad == 0 else _exact_sum(D, T, a, D, T, b, n, eps) / n
            csum[p, j] = acc
        _paper_refresh(p, dist, csum, ids, smax, imax, thr, alpha, k)
    return csum, smax, imax, thr


@njit(cache=True, error_model="numpy")
def _paper_try(p, q, dpq, D, T, ids, dist, flags, csum, smax, imax, thr, alpha, sthr, div_self, pad, n, eps2, eps, dq):
    """Offer candidate ``q`` (direct distance ``dpq``) to the cluster of ``p`` (paper rules).

    Returns ``(admitted 0/1, number of distances computed)``.

    Called after the cheap checks (``q != p``, other group, ``alpha dpq < smax[p]``). Score of a
    member or candidate ``x``: ``alpha d(p, x) + (1 - alpha) (1/k) sum_{i in N_p} d(x, i)``. ``q``
    replaces the worst member when its score is smaller, it is not a member, and no member ``i``
    (nor ``p`` when ``div_self``) has a viewpoint difference (:func:`_view_diff`) ``< sthr`` to ``q``.
    The cluster term is accumulated with an early exit (distances are >= 0, so a partial sum already
    over the bound rejects ``q`` exactly).
    """
    k = ids.shape[1]
    for j in range(k):
        if ids[p, j] == q:
            return 0, 0
    if sthr > 0:
        if div_self and _view_diff(D, T, p, q, n) < sthr:
            return 0, 0
        for j in range(k):
            i = ids[p, j]
            if i >= 0 and _view_diff(D, T, i, q, n) < sthr:
                return 0, 0
    bound = smax[p]
    base = alpha * dpq
    w = (1.0 - alpha) / k
    acc = 0.0
    ne = 0
    for j in range(k):
        i = ids[p, j]
        d = 0.0
        if i >= 0 and w > 0:
            s, bad = _skew_sum(D, T, q, D, T, i, pad, eps2)
            d = np.float64(s) / n if bad == 0 else _exact_sum(D, T, q, D, T, i, n, eps) / n
            ne += 1
        dq[j] = d
        acc += d
        if not base + w * acc < bound:
            return 0, ne
    slot = imax[p]
    old = ids[p, slot]
    tot = 0.0
    for j in range(k):
        i = ids[p, j]
        if j == slot or i < 0:
            continue
        if old >= 0 and w > 0:
            ne += 1
            s, bad = _skew_sum(D, T, old, D, T, i, pad, eps2)
            csum[p, j] -= np.float64(s) / n if bad == 0 else _exact_sum(D, T, old, D, T, i, n, eps) / n
        csum[p, j] += dq[j]
        tot += dq[j]
    csum[p, slot] = tot
    ids[p, slot] = q
    dist[p, slot] = dpq
    flags[p, slot] = 1
    _paper_refresh(p, dist, csum, ids, smax, imax, thr, alpha, k)
    return 1, ne


@_threaded(cache=True, error_model="numpy")
def apply_paper(
    counts,
    buf_a,
    buf_b,
    buf_d,
    D,
    T,
    g,
    use_group,
    ids,
    dist,
    flags,
    csum,
    smax,
    imax,
    thr,
    alpha,
    sthr,
    div_self,
    P,
    nthreads,
    memo,
    mpos,
):
    """Offer buffered pairs to both items' clusters with the paper rules (targets partitioned by thread).

    ``memo (N, R)``, ``mpos (N,)``: per item, a ring of the last ``R`` rejected candidates, cleared
    when the cluster changes. A memoised candidate is skipped: with the cluster unchanged the
    decision would be the same (exact), and the same pair is offered many times (overlapping joins).
    Returns ``(admitted updates, distances computed for cluster scores)``.
    """
    pad, n, eps2, eps = P
    nb_ = counts.shape[0]
    maxp = buf_a.shape[0] // nb_
    k = ids.shape[1]
    R = memo.shape[1]
    upd = np.zeros(nthreads, dtype=np.int64)
    nev = np.zeros(nthreads, dtype=np.int64)
    for t in prange(nthreads):
        dq = np.empty(k, dtype=np.float64)
        u = 0
        ne = 0
        for vl in range(nb_):
            base = vl * maxp
            for e in range(counts[vl]):
                a = buf_a[base + e]
                b = buf_b[base + e]
                if a == b or (use_group and g[a] == g[b]):
                    continue
                ad = alpha * buf_d[base + e]
                for side in range(2):
                    p = a if side == 0 else b
                    q = b if side == 0 else a
                    if p % nthreads != t or not ad < smax[p]:
                        continue
                    seen = False
                    for r in range(R):
                        if memo[p, r] == q:
                            seen = True
                            break
                    if seen:
                        continue
                    x, y = _paper_try(
                        p,
                        q,
                        buf_d[base + e],
                        D,
                        T,
                        ids,
                        dist,
                        flags,
                        csum,
                        smax,
                        imax,
                        thr,
                        alpha,
                        sthr,
                        div_self,
                        pad,
                        n,
                        eps2,
                        eps,
                        dq,
                    )
                    u += x
                    ne += y
                    if x:
                        for r in range(R):
                            memo[p, r] = -1
                    else:
                        memo[p, mpos[p]] = q
                        mpos[p] = (mpos[p] + 1) % R
        upd[t] = u
        nev[t] = ne
    return upd.sum(), nev.sum()


@_threaded(cache=True, error_model="numpy")
def neighbour_dist(D, T, ids, P):
    """``(N, k)`` float64 ``d(X_p, X_ids[p, j])`` (inf where ``ids < 0``)."""
    pad, n, eps2, eps = P
    N, k = ids.shape
    out = np.full((N, k), np.inf, dtype=np.float64)
    for p in prange(N):
        for j in range(k):
            q = ids[p, j]
            if q >= 0:
                s, bad = _skew_sum(D, T, p, D, T, q, pad, eps2)
                out[p, j] = np.float64(s) / n if bad == 0 else _exact_sum(D, T, p, D, T, q, n, eps) / n
    return out


@_threaded(cache=True, error_model="numpy")
def cluster_scores(D, T, ids, P, alpha):
    """``(N, k)`` paper scores ``alpha d(p, x) + (1 - alpha)/k sum_{i in N_p} d(x, i)`` of each member ``x`` (inf if
    none)."""
    pad, n, eps2, eps = P
    N, k = ids.shape
    out = np.full((N, k), np.inf, dtype=np.float64)
    for p in prange(N):
        for j in range(k):
            x = ids[p, j]
            if x < 0:
                continue
            acc = 0.0
            for i in range(k):
                y = ids[p, i]
                if y >= 0 and i != j:
                    s, bad = _skew_sum(D, T, x, D, T, y, pad, eps2)
                    acc += np.float64(s) / n if bad == 0 else _exact_sum(D, T, x, D, T, y, n, eps) / n
            s, bad = _skew_sum(D, T, p, D, T, x, pad, eps2)
            d = np.float64(s) / n if bad == 0 else _exact_sum(D, T, p, D, T, x, n, eps) / n
            out[p, j] = alpha * d + (1.0 - alpha) * acc / k
    return out


def set_threads(n: int | None) -> int:
    """Set numba's thread count (``None``: all) and return the previous one."""
    prev = nb.get_num_threads()
    if n is not None:
        nb.set_num_threads(max(1, min(int(n), nb.config.NUMBA_NUM_THREADS)))
    return prev
