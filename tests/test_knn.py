"""Tests of hoi.knn: the ray-distance kernel, exact and NN-descent top-k, the paper rules, gt mode; and of the 2.5D
items' augmentations (hoi.items) the grouping runs on."""

import functools
import math
import warnings

import numba
import numpy as np
import pytest
import torch

from hoi.geometry import pairwise_ray_distance, points_to_25d, ray_distance
from hoi.items import (
    MIRROR,
    augment,
    flip_items,
    item_keypoint_names,
    item_permutations,
    mirror_permutation,
    permute_items,
)
from hoi.knn import (
    brute_force_knn,
    cross_distances,
    exact_knn,
    grouping_stats,
    gt_neighbours,
    layout_distance,
    nn_descent,
    pair_distances,
    paper_offer,
    synthetic_items,
    view_differences,
)
from hoi.objects import load_template


def _naive_distance(a, b, eps=1e-6):
    """docs/conventions.md formula, one pair at a time in plain Python."""
    n = a.shape[0] - 1
    t, t2 = a[n], b[n]
    total = 0.0
    for i in range(n):
        c = np.cross(a[i], b[i])
        cn = math.sqrt(float(c @ c))
        if cn > eps:
            total += abs(float((t - t2) @ c)) / cn
        else:
            total += float(np.linalg.norm(np.cross(t2 - t, a[i])))
    return total / n


def _random_items(rng, N, n):
    P = rng.normal(scale=0.5, size=(N, n, 3))
    t = rng.normal(size=(N, 3)) * 3
    return points_to_25d(torch.from_numpy(P), torch.from_numpy(t)).numpy()


def _with_degenerate_pairs(X, rng):
    """Append items that share a camera centre, have exactly / nearly parallel rays, or are copies."""
    X = X.copy()
    same_t = X[1].copy()
    same_t[:-1] = _random_items(rng, 1, X.shape[1] - 1)[0, :-1]
    same_t[-1] = X[0, -1]  # same camera as item 0: distance 0
    par = X[0].copy()
    par[-1] = X[0, -1] + np.array([0.3, -0.2, 0.1])  # every ray parallel to item 0's
    near = X[0].copy()
    ang = 1e-4  # just above the parallel switch for some rays
    R = np.array([[1, 0, 0], [0, math.cos(ang), -math.sin(ang)], [0, math.sin(ang), math.cos(ang)]])
    near[:-1] = near[:-1] @ R.T
    near[-1] = X[0, -1] + np.array([0.0, 0.5, 0.5])
    return np.concatenate([X, same_t[None], par[None], near[None], X[:1]])


@pytest.mark.parametrize("n", [7, 25])
@pytest.mark.slow
def test_distance_kernel_matches_naive_loop_and_reference(n):
    rng = np.random.default_rng(n)
    X = _with_degenerate_pairs(_random_items(rng, 30, n), rng)
    N = len(X)
    naive = np.array([[_naive_distance(X[i], X[j]) for j in range(N)] for i in range(N)])
    ref = pairwise_ray_distance(torch.from_numpy(X), torch.from_numpy(X)).numpy()
    fast = cross_distances(X, X)
    np.testing.assert_allclose(fast, naive, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=1e-12)
    assert fast[0, N - 4] == pytest.approx(0.0, abs=1e-12)  # shared camera centre
    assert fast[0, N - 3] > 0.1 and fast[0, N - 1] == 0.0  # parallel fallback, identical copy
    i, j = rng.integers(0, N, 500), rng.integers(0, N, 500)
    np.testing.assert_allclose(pair_distances(X, i, j), naive[i, j], rtol=1e-9, atol=1e-12)
    # float32 search arithmetic: same values to single precision (the nearly parallel pair to ~1e-3,
    # its cross products lose ~4 digits)
    f32 = cross_distances(X, X, dtype=np.float32)
    keep = np.arange(N) != N - 2
    np.testing.assert_allclose(f32[keep][:, keep], naive[keep][:, keep], rtol=2e-4, atol=1e-6)
    np.testing.assert_allclose(f32, naive, rtol=5e-3, atol=1e-6)
    # torch input, batched reference
    np.testing.assert_allclose(
        pair_distances(torch.from_numpy(X), i, j),
        ray_distance(torch.from_numpy(X[i]), torch.from_numpy(X[j])).numpy(),
        rtol=1e-9,
    )


def _recall(found, exact):
    return float(np.mean([len(set(a[a >= 0]) & set(b)) / len(b) for a, b in zip(found, exact)]))


@pytest.mark.slow
def test_exact_brute_force_and_nn_descent_agree_small():
    S = synthetic_items(500, per_archetype=25, seed=3)
    D = cross_distances(S.items, S.items)
    np.fill_diagonal(D, np.inf)
    truth = np.argsort(D, axis=1, kind="stable")[:, :16]
    ids, dist = brute_force_knn(S.items, 16)
    np.testing.assert_array_equal(ids, truth)
    np.testing.assert_allclose(dist, np.take_along_axis(D, truth, 1), rtol=1e-12)
    ex = exact_knn(S.items, 16)
    np.testing.assert_array_equal(ex.neighbours, truth)
    res = nn_descent(S.items, 16)
    assert _recall(res.neighbours, truth) >= 0.99
    assert np.all(np.diff(res.distances, axis=1) >= 0)
    np.testing.assert_allclose(res.distances, np.take_along_axis(D, res.neighbours, 1), rtol=1e-12)
    assert res.stats["iterations"] >= 1 and len(res.stats["update_rate"]) >= 1
    assert res.stats["mean_distance"] == pytest.approx(float(res.distances.mean()))
    # textbook NN-descent (no exploration) on this small set is near exact too
    assert _recall(nn_descent(S.items, 16, explore=0).neighbours, truth) >= 0.97
    # brute force for a subset of queries never returns the query itself
    q = np.array([5, 17, 300])
    qi, _ = brute_force_knn(S.items, 16, queries=q)
    np.testing.assert_array_equal(qi, truth[q])


def test_groups_and_max_distance():
    S = synthetic_items(400, per_archetype=40, frames_per_video=4, seed=4)
    res = nn_descent(S.items, 8, groups=S.video)
    assert not np.any(S.video[res.neighbours] == S.video[:, None])
    cut = float(np.median(res.distances))
    r2 = nn_descent(S.items, 8, groups=S.video, max_distance=cut)
    drop = r2.neighbours < 0
    assert drop.any() and np.all(np.isinf(r2.distances[drop])) and np.all(r2.distances[~drop] <= cut)
    # dropped entries sit at the end of each row
    assert np.all(np.diff(drop.astype(int), axis=1) >= 0)
    assert r2.stats["dropped"] == int(drop.sum())


def _line_items():
    """n = 1 items (one ray each) with hand-computable distances (see test_paper_score_formula)."""
    z = np.zeros(3)
    return np.array(
        [
            [[1, 0, 0], z],  # 0 p: the x axis
            [[0, 0, 1], [0, 1, 0]],  # 1 a: z-direction through (0, 1, 0); d(p, a) = 1
            [[0, 0, 1], [0, 2, 0]],  # 2 b: z-direction through (0, 2, 0); d(p, b) = 2, d(a, b) = 1 (parallel)
            [[0, 1, 0], [0, 0, 3]],  # 3 q: y-direction through (0, 0, 3); d(p, q) = 3, meets a and b: 0
        ],
        dtype=np.float64,
    )


@pytest.mark.slow
def test_paper_score_formula_hand_computed():
    X = _line_items()
    D = cross_distances(X, X)
    np.testing.assert_allclose(D[0, 1:], [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose([D[1, 2], D[3, 1], D[3, 2]], [1, 0, 0], atol=1e-12)
    # alpha = 0.5 (authors' code): a: .5*1 + .5*(0+1)/2 = .75, b: .5*2 + .5*(1+0)/2 = 1.25, q: .5*3 + 0 = 1.5
    adm, after, scores, sq = paper_offer(X, 0, [1, 2], 3, alpha=0.5)
    np.testing.assert_allclose(scores, [0.75, 1.25], atol=1e-12)
    assert sq == pytest.approx(1.5) and not adm and after.tolist() == [1, 2]
    # alpha = 0.2: a: .2 + .8*.5 = .6, b: .4 + .8*.5 = .8 (worst), q: .6 + 0 = .6 < .8 -> replaces b
    adm, after, scores, sq = paper_offer(X, 0, [1, 2], 3, alpha=0.2)
    np.testing.assert_allclose(scores, [0.6, 0.8], atol=1e-12)
    assert sq == pytest.approx(0.6) and adm and after.tolist() == [1, 3]
    # alpha = 1: plain distance, q (3) is farther than the worst member b (2)
    assert not paper_offer(X, 0, [1, 2], 3, alpha=1.0)[0]


def test_paper_mode_key_is_the_cluster_score():
    S = synthetic_items(300, per_archetype=30, seed=5)
    res = nn_descent(S.items, 6, mode="paper")
    X = torch.from_numpy(S.items)
    for p in (0, 7, 123):
        m = res.neighbours[p]
        d_p = ray_distance(X[p][None], X[m]).numpy()
        d_mm = pairwise_ray_distance(X[m], X[m]).numpy()
        want = 0.5 * d_p + 0.5 * d_mm.sum(1) / len(m)
        np.testing.assert_allclose(res.key[p], want, rtol=1e-6)
        np.testing.assert_allclose(res.distances[p], d_p, rtol=1e-9)
    assert grouping_stats(res.neighbours, S.archetype, S.video)["purity"] > 0.95


def _views(layout, cams):
    return points_to_25d(
        torch.from_numpy(np.broadcast_to(layout, (len(cams),) + layout.shape).copy()),
        torch.from_numpy(np.asarray(cams, dtype=np.float64)),
    ).numpy()


def _naive_view_difference(a, b):
    """The authors' ``kps3d_distance`` written out: each point over its own norm, mean |difference| of all coords."""
    total = 0.0
    for pa, pb in zip(a, b):
        na, nb = math.sqrt(sum(v * v for v in pa)), math.sqrt(sum(v * v for v in pb))
        for va, vb in zip(pa, pb):
            total += abs((va / na if na > 0 else 0.0) - (vb / nb if nb > 0 else 0.0))
    return total / (len(a) * 3)


def test_view_difference_matches_the_formula():
    rng = np.random.default_rng(12)
    for n in (1, 8, 11, 30):  # below, at and above the 8-ray padding
        X = rng.normal(size=(12, n + 1, 3)) * rng.uniform(0.1, 5.0, size=(12, n + 1, 1))  # non-unit points
        X[3, 0] = 0.0  # zero points (a zero ray, a camera at the origin) are guarded: they stay zero
        X[4, -1] = 0.0
        i = rng.integers(0, 12, 40)
        j = rng.integers(0, 12, 40)
        i[:2], j[:2] = [3, 4], [4, 4]
        want = np.array([_naive_view_difference(X[a].tolist(), X[b].tolist()) for a, b in zip(i, j)])
        np.testing.assert_allclose(view_differences(X, i, j), want, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(view_differences(X, i, j, dtype=np.float32), want, rtol=1e-5, atol=1e-6)
    assert view_differences(X, [5], [5])[0] < 1e-12  # identical views (fma rounding aside)


def _turned(deg, dist=3.0, el=10.0):
    a, e = math.radians(deg), math.radians(el)
    return [dist * math.cos(e) * math.sin(a), dist * math.sin(e), dist * math.cos(e) * math.cos(a)]


def test_diversity_rule_rejects_a_near_duplicate_view():
    rng = np.random.default_rng(6)
    L = rng.uniform(-0.5, 0.5, size=(10, 3))
    other = rng.uniform(-0.5, 0.5, size=(10, 3))
    X = np.concatenate(
        [
            _views(L, [_turned(a) for a in (0, 90, 180, 270)]),  # 0 p, 1..3 good members (90 degrees apart)
            _views(other, [_turned(225)]),  # 4 a poor member (other layout)
            _views(L, [_turned(90.5, dist=3.002)]),  # 5 near-duplicate view of member 1
            _views(L, [_turned(135)]),  # 6 45 degrees around from members 1 and 2
            _views(L, [_turned(45)]),  # 7 45 degrees around from p and member 1
        ]
    )
    members = [1, 2, 3, 4]
    vd = view_differences(X, [5, 6, 6, 7], [1, 1, 2, 0])
    assert vd[0] < 0.01 and (vd[1:] > 0.25).all()  # the measure: ~0 for the duplicate, ~0.3 at 45 degrees
    for q in (5, 6, 7):  # without the rule every q evicts the poor member
        adm, after, _, _ = paper_offer(X, 0, members, q, similarity_threshold=0.0)
        assert adm and sorted(after.tolist()) == sorted([1, 2, 3, q])
    adm, after, _, _ = paper_offer(X, 0, members, 5, similarity_threshold=0.2)
    assert not adm and after.tolist() == members
    adm, after, _, _ = paper_offer(X, 0, members, 6, similarity_threshold=0.2)
    assert adm and sorted(after.tolist()) == [1, 2, 3, 6]
    # diversity_self compares with p too: 45 degrees from p passes, a near-duplicate of p does not
    adm, _, _, _ = paper_offer(X, 0, members, 7, similarity_threshold=0.2, diversity_self=True)
    assert adm
    Y = np.concatenate([X, _views(L, [_turned(0.5)])])  # 8 near-duplicate of p
    assert paper_offer(Y, 0, members, 8, similarity_threshold=0.0)[0]
    assert paper_offer(Y, 0, members, 8, similarity_threshold=0.2)[0]  # p is not a member
    assert not paper_offer(Y, 0, members, 8, similarity_threshold=0.2, diversity_self=True)[0]
    # the rule rejects below the threshold: q at 45 degrees is rejected once s exceeds its difference
    s = float(min(view_differences(X, [6, 6, 6, 6], members)))
    assert paper_offer(X, 0, members, 6, similarity_threshold=s * 0.999)[0]
    assert not paper_offer(X, 0, members, 6, similarity_threshold=s * 1.001)[0]


@pytest.mark.slow
def test_paper_mode_clusters_have_no_near_duplicates():
    S = synthetic_items(600, per_archetype=60, frames_per_video=6, seed=7)
    # near-duplicates: copies of some items with the camera moved by 1 mm
    dup = S.items[:100].copy()
    dup[:, -1] += 0.001
    X = np.concatenate([S.items, dup])
    s = 0.05
    plain = nn_descent(X, 8)
    res = nn_descent(X, 8, mode="paper", similarity_threshold=s)

    def min_gap(nb):
        gaps = []
        for row in nb:
            m = row[row >= 0]
            a, b = np.triu_indices(len(m), 1)
            gaps.append(view_differences(X, m[a], m[b]).min())
        return np.array(gaps)

    assert min_gap(plain.neighbours).min() < s  # the plain search keeps duplicates together
    assert min_gap(res.neighbours).min() >= s * (1 - 1e-6)  # float32 search, float64 check
    assert res.stats["diversity_dropped_at_start"] > 0
    assert (res.neighbours >= 0).mean() > 0.9  # the clusters are still (nearly) full


def test_flip_and_permutations_valid_and_round_trip():
    rng = np.random.default_rng(8)
    names = item_keypoint_names("skateboard")
    n = len(names)
    assert n == 22 + 8
    sigma = mirror_permutation(names)
    for a, b in [
        ("l_hip", "r_hip"),
        ("r_wrist", "l_wrist"),
        ("pelvis", "pelvis"),
        ("wheel_front_left", "wheel_front_right"),
        ("nose", "nose"),
    ]:
        assert names[sigma[names.index(a)]] == b
    assert np.array_equal(sigma[sigma], np.arange(n))
    Pts = rng.normal(scale=0.5, size=(20, n, 3))
    t = rng.normal(size=(20, 3)) * 3
    X = points_to_25d(torch.from_numpy(Pts), torch.from_numpy(t)).numpy()
    # flip of the 2.5D item == 2.5D item of the mirrored, relabelled 3D points seen from M t
    want = points_to_25d(torch.from_numpy(Pts[:, sigma] @ MIRROR), torch.from_numpy(t @ MIRROR)).numpy()
    np.testing.assert_allclose(flip_items(X, names), want, atol=1e-12)
    np.testing.assert_allclose(flip_items(flip_items(X, names), names), X, atol=1e-12)
    perms = item_permutations("skateboard")
    np.testing.assert_allclose(
        permute_items(X, perms[1]),
        points_to_25d(torch.from_numpy(Pts[:, perms[1]]), torch.from_numpy(t)).numpy(),
        atol=1e-12,
    )
    # augment with the template's (G, K) object permutations
    aug, src, kind = augment(X, names, load_template("skateboard").keypoint_permutations)
    assert aug.shape == (4 * 20, n + 1, 3)
    assert sorted(set(kind)) == ["flip", "flip+perm1", "orig", "perm1"]
    np.testing.assert_allclose(np.linalg.norm(aug[:, :n], axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(aug[:, n], axis=-1), np.linalg.norm(X[src, n], axis=-1), atol=1e-12)
    np.testing.assert_array_equal(aug[kind == "orig"], X)
    np.testing.assert_allclose(aug[kind == "flip"], want, atol=1e-12)
    # the same permutations given over all n rays give the same items
    aug2, _, _ = augment(X, names, perms)
    np.testing.assert_array_equal(aug, aug2)
    # a category without symmetry: originals and flips only
    Xb = X[:, list(range(23)) + [n]]  # 22 joints + the ball's centre, then the camera
    aug3, _, kind3 = augment(Xb, item_keypoint_names("basketball"), load_template("basketball").keypoint_permutations)
    assert aug3.shape[0] == 40 and set(kind3) == {"orig", "flip"}
    with pytest.raises(ValueError, match="no mirror"):
        mirror_permutation(["a_left", "b"])


def test_gt_mode_same_archetype_other_video():
    S = synthetic_items(600, per_archetype=60, frames_per_video=6, seed=9)
    res = gt_neighbours(S.layouts, S.archetype, S.video, 8, items=S.items)
    nb = res.neighbours
    eligible = np.array([np.sum((S.archetype == S.archetype[p]) & (S.video != S.video[p])) for p in range(600)])
    np.testing.assert_array_equal((nb >= 0).sum(1), np.minimum(eligible, 8))  # padded with -1 when short
    assert res.stats["short_items"] == int(np.sum(eligible < 8)) > 0
    v = nb >= 0
    assert np.all((S.archetype[nb] == S.archetype[:, None])[v])
    assert np.all((S.video[nb] != S.video[:, None])[v])
    # ranked by true layout distance, equal to a direct search
    for p in np.flatnonzero(eligible >= 8)[[0, 10, 100]]:
        cand = np.flatnonzero((S.archetype == S.archetype[p]) & (S.video != S.video[p]))
        dl = layout_distance(S.layouts[p][None], S.layouts[cand])
        np.testing.assert_array_equal(nb[p], cand[np.argsort(dl, kind="stable")[:8]])
        np.testing.assert_allclose(res.key[p], np.sort(dl)[:8])
        np.testing.assert_allclose(res.distances[p], pair_distances(S.items, np.full(8, p), nb[p]))
    st = grouping_stats(nb, S.archetype, S.video)
    assert st["purity"] == 1.0 and st["other_video"] == 1.0
    _, c = np.unique(S.archetype, return_counts=True)
    assert st["chance_purity"] == pytest.approx((c * (c - 1)).sum() / (600 * 599))
    # a plain grouping is measured the same way (far above chance here)
    st2 = grouping_stats(nn_descent(S.items, 8).neighbours, S.archetype, S.video)
    assert st2["purity"] > 0.9 > 5 * st2["chance_purity"]


def test_too_few_items():
    S = synthetic_items(10, per_archetype=5, seed=10)
    for fn in (
        lambda **kw: nn_descent(S.items, 16, **kw),
        lambda **kw: exact_knn(S.items, 16, **kw),
        lambda **kw: nn_descent(S.items, 16, mode="paper", **kw),
        lambda **kw: gt_neighbours(S.layouts, S.archetype, S.video, 16, **kw),
    ):
        with pytest.raises(ValueError, match=r"10 items for k = 16"):
            fn()
        with pytest.warns(RuntimeWarning, match="using k = 9"):
            r = fn(shrink_k=True)
        assert r.neighbours.shape == (10, 9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = nn_descent(S.items, 16, shrink_k=True)
    assert np.all(np.sort(r.neighbours, axis=1) == np.array([[j for j in range(10) if j != i] for i in range(10)]))
    with pytest.raises(ValueError):
        nn_descent(S.items[:1], 16, shrink_k=True)


@pytest.mark.slow
def test_reproducible_from_seed():
    S = synthetic_items(3000, per_archetype=30, seed=11)
    a = nn_descent(S.items, 16, seed=1)
    b = nn_descent(S.items, 16, seed=1, n_threads=1)
    c = nn_descent(S.items, 16, seed=2)
    np.testing.assert_array_equal(a.neighbours, b.neighbours)
    np.testing.assert_array_equal(a.distances, b.distances)
    assert a.stats["update_rate"] == b.stats["update_rate"]
    assert c.stats["update_rate"] != a.stats["update_rate"]
    p1 = nn_descent(S.items[:800], 8, mode="paper", similarity_threshold=0.2, seed=3)
    p2 = nn_descent(S.items[:800], 8, mode="paper", similarity_threshold=0.2, seed=3, n_threads=1)
    np.testing.assert_array_equal(p1.neighbours, p2.neighbours)
    np.testing.assert_array_equal(p1.key, p2.key)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba runs one thread here")
def test_one_thread_runs_the_serial_kernels_and_they_agree_with_the_parallel_ones(monkeypatch):
    """hoi.knn._kernels compiles each prange kernel twice: a search on one thread calls the serial ones, on two the
    parallel ones, and both give the same neighbours, distances, keys and update rates, bit for bit."""
    from hoi.knn import _kernels as K

    calls = []
    for name in ("random_init", "cluster_scores"):
        for variant in ("serial", "parallel"):
            kernel = getattr(getattr(K, name), variant)
            spy = functools.partial(lambda kernel, tag, *a: calls.append(tag) or kernel(*a), kernel, (name, variant))
            monkeypatch.setattr(getattr(K, name), variant, spy)
    S = synthetic_items(600, per_archetype=20, seed=5)
    for kw in ({"mode": "plain"}, {"mode": "paper", "similarity_threshold": 0.2}):
        runs = {}
        for n in (1, 2):
            calls.clear()
            runs[n] = nn_descent(S.items, 8, seed=3, n_threads=n, **kw)
            variant = "serial" if n == 1 else "parallel"
            assert ("random_init", variant) in calls and {v for _, v in calls} == {variant}, calls
        np.testing.assert_array_equal(runs[1].neighbours, runs[2].neighbours)
        np.testing.assert_array_equal(runs[1].distances, runs[2].distances)
        np.testing.assert_array_equal(runs[1].key, runs[2].key)
        assert runs[1].stats["update_rate"] == runs[2].stats["update_rate"]
    assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # the search restored the thread count


def test_knn_variants_and_needs():
    """hoi.settings.knn: a variant's overrides on top of the section (and an unknown one named), and which
    groupings must read the train videos' truth, against the modes' definitions: gt groups by the true archetype
    and layout, the oracle grouping runs on the true items; the paper's and the plain grouping read none."""
    from pathlib import Path

    from hoi.config import load_config_file
    from hoi.settings.knn import VARIANTS, knn_needs, knn_settings

    root = Path(__file__).resolve().parents[1]
    config = load_config_file(root / "config/config.yaml", root / "workflow/schemas/config.schema.yaml")
    base = knn_settings(config, "cello")
    assert base["mode"] == config["knn"]["defaults"]["mode"] and knn_needs(base) == {"truth": False}
    assert knn_settings(config, "cello", "gt") == {**base, "mode": "gt"} and knn_needs({**base, "mode": "gt"})["truth"]
    assert knn_needs(knn_settings(config, "cello", "oracle")) == {"truth": True}
    assert knn_needs({**base, "mode": "plain"}) == {"truth": False} and set(VARIANTS) == {"gt", "oracle"}
    with pytest.raises(ValueError, match="unknown knn variant 'sofa'"):
        knn_settings(config, "cello", "sofa")
