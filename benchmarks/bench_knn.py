"""Benchmark of hoi.knn: NN-descent top-16 by ray distance against exact brute force and pynndescent.

Run: ``python benchmarks/bench_knn.py [--sizes 10000,50000,200000] [--per-archetype 100] [--threads 2]``.

Data: ``hoi.knn.synthetic_items``: N 2.5D items (n = 25 keypoints + camera) from N / per-archetype
random 3D layouts with 2 cm keypoint jitter, each item seen from its own random camera (2-6 m),
via ``points_to_25d``. The true neighbours of an item are other views of its archetype.

For every size it prints, measured in this process: the exact brute-force top-k (all queries up to
``--exact-max`` items, else a random sample of ``--queries`` query items), then the time and
recall@k (against that exact top-k) of

- ``hoi plain``: ``nn_descent(mode="plain")`` with its defaults (random init, NN-descent joins, and
  512 random comparisons per item and iteration with exact pruning);
- ``hoi plain explore=0``: textbook NN-descent (no exploration);
- ``pynndescent``: ``NNDescent`` with the same metric written in numba on the flattened
  ``(n + 1) * 3`` float32 vector, ``n_neighbors = k + 1`` (it returns the item itself), the same
  thread count: with its default RP-tree initialisation (``tree``), with ``tree_init=False``
  (random initialisation like ours, ``random``) and with ``tree_init=False, max_candidates=60``
  (its most thorough setting, ``random60``);
- ``hoi plain at matched recall``: the cheapest ``hoi plain`` run (``n_iters`` from a ladder) whose
  recall reaches the best recall of the pynndescent runs, for the "equal recall" comparison;

with the ratio ``time(row) / time(hoi plain)`` (the matched row: time(best peer) / time(matched
hoi)). Both libraries are compiled (warm-up run on 2,000 items) before anything is timed.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from hoi.knn import brute_force_knn, nn_descent, synthetic_items


@numba.njit(fastmath=True)
def ray_metric(x, y):
    """docs/conventions.md ray distance on flattened ``(n + 1) * 3`` vectors (pynndescent custom metric)."""
    n = x.shape[0] // 3 - 1
    o = 3 * n
    tx = x[o] - y[o]
    ty = x[o + 1] - y[o + 1]
    tz = x[o + 2] - y[o + 2]
    s = 0.0
    for i in range(n):
        ax = x[3 * i]
        ay = x[3 * i + 1]
        az = x[3 * i + 2]
        bx = y[3 * i]
        by = y[3 * i + 1]
        bz = y[3 * i + 2]
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        cn = np.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > 1e-6:
            s += abs(tx * cx + ty * cy + tz * cz) / cn
        else:
            px = ty * az - tz * ay
            py = tz * ax - tx * az
            pz = tx * ay - ty * ax
            s += np.sqrt(px * px + py * py + pz * pz)
    return s / n


#: pynndescent configurations: name shown, NNDescent keyword arguments.
PEERS = {
    "tree": ("pynndescent (RP-tree init)", {}),
    "random": ("pynndescent (random init)", {"tree_init": False}),
    "random60": ("pynndescent (random, mc=60)", {"tree_init": False, "max_candidates": 60}),
}
#: n_iters tried, in order, for the matched-recall row.
MATCH_LADDER = (2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 30)


def recall(found: np.ndarray, exact: np.ndarray, queries: np.ndarray) -> float:
    """Mean over queries of |found_q & exact_q| / k; ``found (N, >=k)`` may contain the query itself."""
    k = exact.shape[1]
    hits = 0
    for row, q in zip(exact, queries):
        f = found[q]
        f = f[(f != q) & (f >= 0)][:k]
        hits += len(np.intersect1d(f, row))
    return hits / (k * len(queries))


def run_pynndescent(flat: np.ndarray, k: int, seed: int, threads: int, **kw):
    from pynndescent import NNDescent

    t0 = time.perf_counter()
    index = NNDescent(flat, metric=ray_metric, n_neighbors=k + 1, random_state=seed, n_jobs=threads, **kw)
    ids, _ = index.neighbor_graph
    return time.perf_counter() - t0, ids


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="10000,50000,200000", help="comma-separated numbers of items")
    ap.add_argument("--k", type=int, default=16)
    ap.add_argument("--per-archetype", type=int, default=100, help="items per archetype (N / archetypes)")
    ap.add_argument("--queries", type=int, default=1000, help="sampled queries above --exact-max")
    ap.add_argument("--exact-max", type=int, default=50000, help="largest N with all items as queries")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--peers",
        default="tree,random,random60",
        help="pynndescent runs, comma-separated: tree, random, random60 (or '' for none)",
    )
    ap.add_argument("--no-match", action="store_true", help="skip the matched-recall hoi runs")
    ap.add_argument("--no-textbook", action="store_true", help="skip the explore=0 run")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    peers = [p for p in args.peers.split(",") if p]
    numba.set_num_threads(args.threads)
    k = args.k

    # compile both libraries before timing anything
    w = synthetic_items(2000, per_archetype=args.per_archetype, seed=99).items
    nn_descent(w, k, n_threads=args.threads)
    nn_descent(w, k, explore=0, n_threads=args.threads)
    brute_force_knn(w[:100], k)
    for p in peers:
        run_pynndescent(w.reshape(len(w), -1).astype(np.float32), k, 0, args.threads, **PEERS[p][1])

    print(
        f"hoi.knn benchmark: k = {k}, n = 25 keypoints, {args.per_archetype} items per archetype, "
        f"{args.threads} threads (numba {numba.__version__})"
    )
    header = f"{'N':>8} | {'method':<28} | {'time s':>8} | {f'recall@{k}':>9} | {'peer/hoi':>8} | note"
    print(header)
    print("-" * len(header))
    for N in sizes:
        S = synthetic_items(N, per_archetype=args.per_archetype, seed=args.seed + N)
        X = S.items
        rng = np.random.default_rng(args.seed + 1)
        queries = np.arange(N) if N <= args.exact_max else np.sort(rng.choice(N, args.queries, replace=False))
        t0 = time.perf_counter()
        exact, _ = brute_force_knn(X, k, queries=queries)
        t_exact = time.perf_counter() - t0
        note = "all queries" if len(queries) == N else f"{len(queries)} sampled queries"
        print(
            f"{N:>8} | {'exact brute force (f64)':<28} | {t_exact:>8.1f} | {1.0:>9.4f} | {'':>8} | {note}", flush=True
        )

        res = nn_descent(X, k, n_threads=args.threads, seed=args.seed)
        t_hoi = res.stats["time_s"]
        r_hoi = recall(res.neighbours, exact, queries)
        print(
            f"{N:>8} | {'hoi plain':<28} | {t_hoi:>8.1f} | {r_hoi:>9.4f} | {1.0:>8.2f} | "
            f"{res.stats['iterations']} it, {res.stats['distance_evals'] / N:.0f} dist/item",
            flush=True,
        )
        if not args.no_textbook:
            r0 = nn_descent(X, k, explore=0, n_threads=args.threads, seed=args.seed)
            print(
                f"{N:>8} | {'hoi plain explore=0':<28} | {r0.stats['time_s']:>8.1f} | "
                f"{recall(r0.neighbours, exact, queries):>9.4f} | {r0.stats['time_s'] / t_hoi:>8.2f} | "
                f"{r0.stats['iterations']} it, {r0.stats['distance_evals'] / N:.0f} dist/item",
                flush=True,
            )
        flat = X.reshape(N, -1).astype(np.float32)
        best = None
        for p in peers:
            name, kw = PEERS[p]
            t_p, ids = run_pynndescent(flat, k, args.seed, args.threads, **kw)
            r_p = recall(ids, exact, queries)
            if best is None or r_p > best[1]:
                best = (t_p, r_p, name)
            print(
                f"{N:>8} | {name:<28} | {t_p:>8.1f} | {r_p:>9.4f} | {t_p / t_hoi:>8.2f} | {kw or 'defaults'}",
                flush=True,
            )
        if best is not None and not args.no_match:
            for it in MATCH_LADDER:
                rm = nn_descent(X, k, n_iters=it, delta=0.0, n_threads=args.threads, seed=args.seed)
                r_m = recall(rm.neighbours, exact, queries)
                if r_m >= best[1] or it == MATCH_LADDER[-1]:
                    print(
                        f"{N:>8} | {'hoi plain at matched recall':<28} | {rm.stats['time_s']:>8.1f} | "
                        f"{r_m:>9.4f} | {best[0] / rm.stats['time_s']:>8.2f} | n_iters={it}; "
                        f"vs {best[2]}",
                        flush=True,
                    )
                    break


if __name__ == "__main__":
    main()
