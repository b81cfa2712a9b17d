"""Tests of the part-labelled click simulator (hoi.synth.clicks) and the object 6D pose solver
(hoi.objpose.clicks): render an object at a random pose, click its part outlines, solve
from a perturbed detector-like init, compare with the truth (symmetry-aware)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi.objects import load_template, rotation_error_deg
from hoi.objpose.clicks import (
    ObjectPoseFit,
    click_objective,
    click_residuals,
    part_point_sets,
    solve_object_pose,
    solve_object_poses,
)
from hoi.render import rasterize
from hoi.synth.clicks import edge_pixels, part_label_map, simulate_part_clicks

W, H = 320, 240
K = np.array([300.0, 300.0, 160.0, 120.0])


# ----------------------------------------------------------------------------- helpers
def object_depth(tpl) -> float:
    """Depth at which the object's size spans ~55 % of the image width."""
    return K[0] * tpl.typical_size / (0.55 * W)


def render(tpl, R, t, extra=()):
    return rasterize([(tpl.vertices @ R.T + t, tpl.faces), *extra], *K, W, H)


def scene(category, seed, noise_px=0.0, min_clicks=12, min_parts=3):
    """A random pose with enough visible parts to annotate; returns tpl, R, t, fragments, clicks
    (clicks with the same click rng for every noise level, so only the noise differs)."""
    tpl = load_template(category)
    rng = np.random.default_rng(seed)
    z = object_depth(tpl)
    for _ in range(50):
        R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        t = np.array([rng.uniform(-0.08, 0.08) * z, rng.uniform(-0.08, 0.08) * z, z])
        fr = render(tpl, R, t)
        clicks = simulate_part_clicks(
            fr, 0, tpl.face_part, len(tpl.part_names), np.random.default_rng(seed + 1000), noise_px=noise_px
        )
        ok = clicks[:, 2] >= 0
        if ok.sum() >= min_clicks and len(np.unique(clicks[ok, 2])) >= min_parts:
            return tpl, R, t, fr, clicks
    raise AssertionError("no annotatable pose found")


def perturbed_init(R, t, seed, deg=(15.0, 25.0), depth=0.2):
    """A detector-like init: ``deg`` degrees off about a random axis, ``depth`` fraction off along the ray."""
    rng = np.random.default_rng(seed + 2000)
    ax = rng.normal(size=3)
    ax /= np.linalg.norm(ax)
    R0 = Rotation.from_rotvec(ax * np.radians(rng.uniform(*deg))).as_matrix() @ R
    t0 = t * (1.0 + depth * (1 if rng.random() < 0.5 else -1))
    return R0, t0


def errors(fit, tpl, R, t):
    return float(rotation_error_deg(fit.R, R, tpl.symmetry)), float(np.linalg.norm(fit.t - t))


# ----------------------------------------------------------------------------- click simulator
def test_clicks_lie_on_edges_of_visible_parts():
    tpl = load_template("bicycle")
    R = Rotation.from_euler("y", 80, degrees=True).as_matrix()
    t = np.array([0.0, 0.0, object_depth(tpl)])
    # an occluder in front of the left half (mesh 0); the bicycle is mesh 1
    q = np.array([[-2.0, -2.0, 1.0], [-0.1, -2.0, 1.0], [-0.1, 2.0, 1.0], [-2.0, 2.0, 1.0]])
    fr = rasterize([(q, np.array([[0, 1, 2], [0, 2, 3]])), (tpl.vertices @ R.T + t, tpl.faces)], *K, W, H)
    P = len(tpl.part_names)
    clicks = simulate_part_clicks(
        fr, 1, tpl.face_part, P, np.random.default_rng(0), per_part=4, max_clicks=24, noise_px=0.0, min_part_px=12
    )
    assert clicks.shape == (24, 3)
    ok = clicks[:, 2] >= 0
    assert ok.sum() >= 12
    assert np.isnan(clicks[~ok, :2]).all() and (clicks[~ok, 2] == -1).all()
    labels = part_label_map(fr, 1, tpl.face_part)
    areas = np.bincount(labels[labels >= 0], minlength=P)
    for u, v, p in clicks[ok]:
        assert (u - 0.5) == int(u - 0.5) and (v - 0.5) == int(v - 0.5)  # pixel centres
        i, j = int(v), int(u)
        assert fr.instance_id[i, j] == 1 and labels[i, j] == p  # visible, on the labelled part
        assert edge_pixels(labels == p)[i, j]  # on the part region's edge
        nb = [labels[a, b] for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)) if 0 <= a < H and 0 <= b < W]
        assert any(n != p for n in nb)
        assert areas[int(p)] >= 12
    counts = np.bincount(clicks[ok, 2].astype(int), minlength=P)
    assert counts.max() <= 4
    # the occluder hides part of the bicycle: no click lands on it
    assert (fr.instance_id[clicks[ok, 1].astype(int), clicks[ok, 0].astype(int)] == 1).all()
    assert fr.mask(0).any() and (fr.mask(0) & (labels >= 0)).sum() == 0
    # reproducible from the rng; another seed clicks elsewhere
    again = simulate_part_clicks(fr, 1, tpl.face_part, P, np.random.default_rng(0), noise_px=0.0)
    np.testing.assert_array_equal(again, clicks)
    other = simulate_part_clicks(fr, 1, tpl.face_part, P, np.random.default_rng(1), noise_px=0.0)
    assert not np.array_equal(np.nan_to_num(other), np.nan_to_num(clicks))
    # noise moves the same clicks by about noise_px
    noisy = simulate_part_clicks(fr, 1, tpl.face_part, P, np.random.default_rng(0), noise_px=2.0)
    d = noisy[ok, :2] - clicks[ok, :2]
    assert np.array_equal(noisy[:, 2], clicks[:, 2])
    assert 1.0 < d.std() < 3.5


def test_clicks_budget_and_small_parts():
    tpl = load_template("bicycle")
    R = Rotation.from_euler("y", 80, degrees=True).as_matrix()
    t = np.array([0.0, 0.0, object_depth(tpl)])
    fr = render(tpl, R, t)
    P = len(tpl.part_names)
    labels = part_label_map(fr, 0, tpl.face_part)
    areas = np.bincount(labels[labels >= 0], minlength=P)
    c = simulate_part_clicks(
        fr, 0, tpl.face_part, P, np.random.default_rng(0), per_part=3, max_clicks=10, noise_px=0.0, min_part_px=200
    )
    ok = c[:, 2] >= 0
    assert ok.sum() == min(10, 3 * int((areas >= 200).sum()))
    assert set(c[ok, 2].astype(int)) <= set(np.flatnonzero(areas >= 200))
    # round-robin: every eligible part gets a click before any gets a third
    if (areas >= 200).sum() <= 10:
        assert set(c[ok, 2].astype(int)) == set(np.flatnonzero(areas >= 200))
    with pytest.raises(ValueError):
        simulate_part_clicks(fr, 0, tpl.face_part, 3, np.random.default_rng(0))  # labels beyond n_parts
    empty = rasterize([(tpl.vertices + [0, 0, -5.0], tpl.faces)], *K, W, H)
    e = simulate_part_clicks(empty, 0, tpl.face_part, P, np.random.default_rng(0))
    assert (e[:, 2] == -1).all()


# ----------------------------------------------------------------------------- point sets
def test_part_point_sets_cover_long_edges():
    tpl = load_template("bicycle")
    pts, part = part_point_sets(tpl)
    assert len(pts) > tpl.num_vertices and len(pts) == len(part)
    np.testing.assert_array_equal(pts[: tpl.num_vertices], tpl.vertices)
    F, V = tpl.faces, tpl.vertices
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fp = np.tile(tpl.face_part, 3)
    L = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    k = int(np.argmax(L))  # the longest edge: its midpoint is within spacing/2 of a point of its part
    mid = V[e[k]].mean(0)
    own = pts[part == fp[k]]
    assert np.linalg.norm(own - mid, axis=1).min() <= 0.03 * tpl.typical_size / 2 + 1e-9
    v_only, _ = part_point_sets(tpl, 0.0)
    assert len(v_only) == tpl.num_vertices


# ----------------------------------------------------------------------------- solver accuracy
@pytest.mark.parametrize(
    "category,seed",
    [
        ("bicycle", 0),
        ("bicycle", 1),
        ("tennis_racket", 0),
        ("tennis_racket", 2),
        ("skateboard", 0),
        ("skateboard", 3),
        ("violin", 0),
        ("violin", 1),
    ],
)
@pytest.mark.slow
def test_recovers_pose_from_clean_clicks(category, seed):
    tpl, R, t, _, clicks = scene(category, seed)
    R0, t0 = perturbed_init(R, t, seed)
    assert 14.0 < rotation_error_deg(R0, R, tpl.symmetry) < 26.0
    fit = solve_object_pose(clicks, tpl, K, R0, t0)
    assert isinstance(fit, ObjectPoseFit) and fit.R.shape == (3, 3) and fit.t.shape == (3,)
    rot, tr = errors(fit, tpl, R, t)
    assert rot < 3.0, rot
    assert tr < 0.03 * t[2], (tr, t[2])
    assert fit.converged and fit.n_clicks == int((clicks[:, 2] >= 0).sum())
    assert fit.residual_px < 1.5 and fit.residual_px < 0.5 * fit.residual_px_init
    np.testing.assert_allclose(fit.R @ fit.R.T, np.eye(3), atol=1e-9)


@pytest.mark.slow
def test_loss_lower_at_truth_than_at_init():
    for category, seed in (("violin", 0), ("skateboard", 0)):
        for noise in (0.0, 2.0):
            tpl, R, t, _, clicks = scene(category, seed, noise_px=noise)
            R0, t0 = perturbed_init(R, t, seed)
            l_true = click_objective(clicks, tpl, K, R, t)
            l_init = click_objective(clicks, tpl, K, R0, t0)
            assert l_true < 0.2 * l_init, (category, noise, l_true, l_init)
            fit = solve_object_pose(clicks, tpl, K, R0, t0)
            assert click_objective(clicks, tpl, K, fit.R, fit.t) < 0.2 * l_init
            # the robust loss agrees on the ordering
            assert click_objective(clicks, tpl, K, R, t, robust=True) < click_objective(
                clicks, tpl, K, R0, t0, robust=True
            )
            # per-click residuals: finite on clicks, NaN on padding, small at the truth when clean
            d = click_residuals(clicks, tpl, K, R, t)
            ok = clicks[:, 2] >= 0
            assert np.isfinite(d[ok]).all() and np.isnan(d[~ok]).all()
            if noise == 0.0:
                assert np.nanmax(d) < 3.0


def test_symmetric_twin_init_is_resolved_by_part_labels():
    """A skateboard init near the nose/tail twin of the truth: the part labels (front vs rear
    trucks and wheels) tell them apart, and the labelled pose is recovered."""
    tpl, R, t, _, clicks = scene("skateboard", 3)
    S = tpl.symmetry.rotations[1]
    R0, t0 = perturbed_init(R @ S, t, 3, deg=(10.0, 12.0))
    assert rotation_error_deg(R0, R) > 160.0 and rotation_error_deg(R0, R, tpl.symmetry) < 13.0
    fit = solve_object_pose(clicks, tpl, K, R0, t0)
    rot, tr = errors(fit, tpl, R, t)
    assert rot < 3.0 and tr < 0.03 * t[2]
    assert float(rotation_error_deg(fit.R, R)) < 3.0  # the labelled pose, not the twin


def test_symmetric_alternatives_of_the_init_are_tried():
    """With no iterations at all, the start that wins is chosen among the init and its symmetric
    twins ``init @ S`` by the objective: the twin of a flipped init is the truth."""
    tpl, R, t, _, clicks = scene("skateboard", 3)
    S = tpl.symmetry.rotations[1]
    R0, t0 = perturbed_init(R @ S, t, 3, deg=(2.0, 3.0), depth=0.0)
    kw = dict(iters=0, n_restarts=0, depth_restarts=())
    fit = solve_object_pose(clicks, tpl, K, R0, t0, **kw)
    assert float(rotation_error_deg(fit.R, R)) < 3.5
    np.testing.assert_allclose(fit.R, R0 @ S, atol=1e-12)
    assert not fit.converged  # the iteration cap (0) was hit
    off = solve_object_pose(clicks, tpl, K, R0, t0, symmetric_init=False, **kw)
    np.testing.assert_allclose(off.R, R0, atol=1e-12)


@pytest.mark.slow
def test_robust_loss_limits_outlier_clicks():
    for category, seed in (("tennis_racket", 0), ("skateboard", 0)):
        tpl, R, t, _, clicks = scene(category, seed)
        R0, t0 = perturbed_init(R, t, seed)
        c = clicks.copy()
        ok = np.flatnonzero(c[:, 2] >= 0)
        rng = np.random.default_rng(5)
        bad = rng.choice(ok, 3, replace=False)  # 3 gross mis-clicks, 40 px off
        ang = rng.uniform(0, 2 * np.pi, 3)
        c[bad, 0] += 40 * np.cos(ang)
        c[bad, 1] += 40 * np.sin(ang)
        fit = solve_object_pose(c, tpl, K, R0, t0)
        rot, tr = errors(fit, tpl, R, t)
        assert rot < 5.0 and tr < 0.1 * t[2], (category, rot, tr)
        plain = solve_object_pose(c, tpl, K, R0, t0, robust=False)
        assert errors(plain, tpl, R, t)[0] > rot


@pytest.mark.slow
def test_error_grows_gracefully_with_noise():
    rot = {0.0: [], 2.0: [], 5.0: []}
    trn = {0.0: [], 2.0: [], 5.0: []}
    for category, seed in (("bicycle", 0), ("violin", 1), ("tennis_racket", 2)):
        for noise in rot:
            tpl, R, t, _, clicks = scene(category, seed, noise_px=noise)
            R0, t0 = perturbed_init(R, t, seed)
            fit = solve_object_pose(clicks, tpl, K, R0, t0)
            assert np.isfinite(fit.R).all() and np.isfinite(fit.t).all()
            r, d = errors(fit, tpl, R, t)
            rot[noise].append(r)
            trn[noise].append(d / t[2])
    med_r = {k: float(np.median(v)) for k, v in rot.items()}
    med_t = {k: float(np.median(v)) for k, v in trn.items()}
    assert med_r[0.0] < 2.0 and med_t[0.0] < 0.02
    # monotone-ish: more noise, no better (with a little slack) ...
    assert med_r[0.0] <= med_r[2.0] + 0.5 <= med_r[5.0] + 1.0, med_r
    # ... but bounded: no blow-up
    assert max(rot[2.0]) < 15.0 and max(rot[5.0]) < 35.0, rot
    assert max(trn[2.0]) < 0.15 and max(trn[5.0]) < 0.35, trn


@pytest.mark.slow
def test_global_restarts_without_init():
    tpl, R, t, _, clicks = scene("bicycle", 1)
    fit = solve_object_pose(clicks, tpl, K)  # no detector estimate at all
    rot, tr = errors(fit, tpl, R, t)
    assert rot < 3.0 and tr < 0.03 * t[2]
    assert np.isnan(fit.residual_px_init) and fit.residual_px < 1.5


def test_spherical_object_solves_translation_only():
    tpl, R, t, _, clicks = scene("basketball", 0, min_clicks=4, min_parts=1)
    R0 = Rotation.from_euler("xyz", [30, 40, 50], degrees=True).as_matrix()
    fit = solve_object_pose(clicks, tpl, K, R0, t * 1.2 + [0.02, -0.02, 0.0])
    np.testing.assert_allclose(fit.R, R0, atol=1e-12)
    assert np.linalg.norm(fit.t - t) < 0.03 * t[2]


# ----------------------------------------------------------------------------- batch + smoothing
def _sequence(category, B, noise_px, seed=0):
    tpl = load_template(category)
    z = object_depth(tpl)
    Rb = Rotation.from_euler("xyz", [50, 30, 10], degrees=True).as_matrix()
    Rs, ts, C = [], [], []
    for b in range(B):
        R = Rotation.from_rotvec([0.0, 0.02 * b, 0.01 * b]).as_matrix() @ Rb
        t = np.array([0.002 * b * z, 0.0, z * (1.0 + 0.005 * b)])
        fr = render(tpl, R, t)
        C.append(
            simulate_part_clicks(
                fr, 0, tpl.face_part, len(tpl.part_names), np.random.default_rng(seed * 100 + b), noise_px=noise_px
            )
        )
        Rs.append(R)
        ts.append(t)
    rng = np.random.default_rng(seed + 7)
    Rs, ts = np.array(Rs), np.array(ts)
    R0 = np.array([Rotation.from_rotvec(rng.normal(0, 0.2, 3)).as_matrix() @ R for R in Rs])
    t0 = ts * np.exp(rng.normal(0, 0.2, (B, 1)))
    return tpl, Rs, ts, np.array(C), R0, t0


def _jitter(R, t, Rs, ts):
    """Mean frame-to-frame motion error: rotation (deg) and translation (m)."""
    dR = [float(rotation_error_deg(R[b + 1] @ R[b].T, Rs[b + 1] @ Rs[b].T)) for b in range(len(R) - 1)]
    dt = np.linalg.norm(np.diff(t, axis=0) - np.diff(ts, axis=0), axis=1)
    return float(np.mean(dR)), float(np.mean(dt))


@pytest.mark.slow
def test_temporal_smoothing_reduces_jitter():
    B = 10
    tpl, Rs, ts, C, R0, t0 = _sequence("violin", B, noise_px=3.0)
    Kb = np.tile(K, (B, 1))
    free = solve_object_poses(C, tpl, Kb, R0, t0, np.ones(B), smooth_weight=0.0)
    smooth = solve_object_poses(C, tpl, Kb, R0, t0, np.ones(B), smooth_weight=3.0)
    assert free.R.shape == (B, 3, 3) and free.t.shape == (B, 3) and free.residual_px.shape == (B,)
    jr0, jt0 = _jitter(free.R, free.t, Rs, ts)
    jr1, jt1 = _jitter(smooth.R, smooth.t, Rs, ts)
    assert jr1 < 0.5 * jr0 and jt1 < 0.5 * jt0, (jr0, jr1, jt0, jt1)
    # smoothing does not cost accuracy, and still fits the clicks
    e0 = rotation_error_deg(free.R, Rs, tpl.symmetry).mean()
    e1 = rotation_error_deg(smooth.R, Rs, tpl.symmetry).mean()
    assert e1 < 1.2 * e0 + 1.0
    assert np.all(smooth.residual_px < 4.0)


@pytest.mark.slow
def test_batched_matches_single_frame_solves():
    B = 3
    tpl, Rs, ts, C, R0, t0 = _sequence("tennis_racket", B, noise_px=1.0, seed=1)
    batch = solve_object_poses(C, tpl, K, R0, t0, 1.0)  # K (4,) and a scalar scale broadcast
    for b in range(B):
        one = solve_object_pose(C[b], tpl, K, R0[b], t0[b])
        assert rotation_error_deg(one.R, batch.R[b]) < 0.05
        assert np.linalg.norm(one.t - batch.t[b]) < 1e-3
        assert one.n_clicks == batch.n_clicks[b]


@pytest.mark.slow
def test_scale_is_respected():
    """A 1.3x larger object at 1.3x the depth looks the same: with the scale given, depth follows."""
    tpl, R, t, _, clicks = scene("bicycle", 0)
    R0, t0 = perturbed_init(R, t, 0)
    fit = solve_object_pose(clicks, tpl, K, R0, 1.3 * t0, scale=1.3)
    assert rotation_error_deg(fit.R, R, tpl.symmetry) < 3.0
    assert np.linalg.norm(fit.t - 1.3 * t) < 0.03 * 1.3 * t[2]


# ----------------------------------------------------------------------------- degenerate inputs
@pytest.mark.slow
def test_too_few_clicks_returns_init():
    tpl, R, t, _, clicks = scene("violin", 0)
    R0, t0 = perturbed_init(R, t, 0)
    few = clicks.copy()
    few[2:] = [np.nan, np.nan, -1]
    fit = solve_object_pose(few, tpl, K, R0, t0)
    assert not fit.converged and fit.n_clicks == 2
    np.testing.assert_array_equal(fit.R, R0)
    np.testing.assert_array_equal(fit.t, t0)
    with pytest.raises(ValueError, match="fewer than 3 valid clicks"):
        solve_object_pose(few, tpl, K)  # and no usable init
    # in a batch with smoothing: that frame stays at its init, its neighbours are solved
    B = 3
    tpl, Rs, ts, C, Ri, ti = _sequence("violin", B, noise_px=0.0)
    C[1, 2:] = [np.nan, np.nan, -1]
    f = solve_object_poses(C, tpl, K, Ri, ti, np.ones(B), smooth_weight=1.0)
    assert list(f.converged) == [True, False, True]
    np.testing.assert_array_equal(f.R[1], Ri[1])
    np.testing.assert_array_equal(f.t[1], ti[1])
    assert rotation_error_deg(f.R[[0, 2]], Rs[[0, 2]], tpl.symmetry).max() < 3.0


@pytest.mark.slow
def test_nan_padding_is_ignored():
    tpl, R, t, _, clicks = scene("tennis_racket", 0)
    R0, t0 = perturbed_init(R, t, 0)
    ok = clicks[clicks[:, 2] >= 0]
    pad = np.concatenate(
        [
            [[np.nan, np.nan, -1.0]],
            ok[:5],
            [[np.nan, 10.0, 1.0], [20.0, 30.0, -1.0], [5.0, 5.0, np.nan]],
            ok[5:],
            np.full((6, 3), np.nan),
        ]
    )
    a = solve_object_pose(ok, tpl, K, R0, t0)
    b = solve_object_pose(pad, tpl, K, R0, t0)
    assert b.n_clicks == len(ok)
    assert rotation_error_deg(a.R, b.R) < 1e-6 and np.linalg.norm(a.t - b.t) < 1e-9
    assert np.isclose(a.residual_px, b.residual_px)


def test_bad_inputs_raise():
    tpl, R, t, _, clicks = scene("tennis_racket", 0)
    bad = clicks.copy()
    bad[0, 2] = len(tpl.part_names)
    with pytest.raises(ValueError, match="out of range"):
        solve_object_pose(bad, tpl, K, R, t)
    with pytest.raises(ValueError):
        solve_object_pose(clicks[:, :2], tpl, K, R, t)
    with pytest.raises(ValueError):
        solve_object_pose(clicks, tpl, K, R, t, scale=0.0)
    with pytest.raises(ValueError):
        solve_object_pose(clicks, tpl, [300.0, 300.0, 160.0], R, t)


# ----------------------------------------------------------------------------- search kernels
def _torch_nearest(P32, part_slices, R, t, s, Kr, uv, lab, valid, step):
    """Reference for the float32 nearest-point search of ``_match_points``: the plain torch expressions (per
    block of rows and per part, the row's clicks of that part padded to the largest count, ``du * du + dv * dv``
    over ``(n, kmax, part points)``, ``argmin``). Returns ``idx (N, M)`` int64."""
    import torch

    N, M = lab.shape
    idx = torch.zeros(N, M, dtype=torch.long)
    R32, t32, s32, K32, uv32 = (x.to(torch.float32) for x in (R, t, s, Kr, uv))
    for a in range(0, N, step):
        b = min(N, a + step)
        X = s32[a:b, None, None] * torch.einsum("pj,nij->npi", P32, R32[a:b]) + t32[a:b, None, :]
        z = X[..., 2].clamp_min(1e-6)
        pu = K32[a:b, None, 0] * X[..., 0] / z + K32[a:b, None, 2]
        pv = K32[a:b, None, 1] * X[..., 1] / z + K32[a:b, None, 3]
        la, val, cu, cv = lab[a:b], valid[a:b], uv32[a:b, :, 0], uv32[a:b, :, 1]
        for p, sl in enumerate(part_slices):
            sel = val & (la == p)
            kmax = int(sel.sum(1).max())
            if kmax == 0:
                continue
            slots = torch.argsort((~sel).to(torch.int8), dim=1, stable=True)[:, :kmax]
            used = torch.gather(sel, 1, slots)
            du = torch.gather(cu, 1, slots)[:, :, None] - pu[:, None, sl]
            dv = torch.gather(cv, 1, slots)[:, :, None] - pv[:, None, sl]
            j = (du * du + dv * dv).argmin(-1) + sl.start
            rows = torch.arange(a, b)[:, None].expand_as(slots)
            idx[rows[used], slots[used]] = j[used]
    return idx.numpy()


def _search_problem(rng, sizes, nan_point=False):
    """Random part point sets (``sizes`` points per part, some duplicated so that distances tie) as the
    ``_Problem`` fields the search reads."""
    from types import SimpleNamespace

    import torch

    pts = []
    for n in sizes:
        p = rng.normal(size=(n, 3)) * 0.3
        if n >= 4:
            p[n // 2 :: 3] = p[0]  # exact duplicates: ties of the distance, the first must win
        pts.append(p)
    P = np.concatenate(pts)
    if nan_point:
        P[sizes[0] // 2] = np.nan
    bounds = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    points = torch.as_tensor(P, dtype=torch.float64)
    prob = SimpleNamespace(points=points, points32=points.to(torch.float32), bounds=bounds, n_parts=len(sizes))
    return prob, [slice(int(bounds[p]), int(bounds[p + 1])) for p in range(len(sizes))]


def _search_rows(rng, N, M, clicked_parts):
    """``N`` random rows of ``M`` clicks on the parts ``clicked_parts``: poses, scales, intrinsics, clicks."""
    import torch

    R = torch.as_tensor(Rotation.random(N, random_state=rng.integers(1 << 31)).as_matrix())
    t = torch.as_tensor(np.c_[rng.normal(size=(N, 2)) * 0.2, rng.uniform(1.5, 3.0, N)])
    s = torch.as_tensor(rng.uniform(0.8, 1.2, N))
    Kr = torch.as_tensor(np.tile([300.0, 310.0, 160.0, 120.0], (N, 1)))
    uv = torch.as_tensor(np.round(rng.uniform(60, 260, size=(N, M, 2))))  # integer pixels: more ties
    lab = torch.as_tensor(rng.choice(clicked_parts, size=(N, M)))
    valid = torch.as_tensor(rng.random((N, M)) < 0.7)
    valid[0] = False  # a row without valid clicks
    t[1, 2] = -0.5  # a row behind the camera: every z clamped, projections equal within parts (ties)
    return R, t, s, Kr, uv, lab, valid


@pytest.mark.parametrize("seed", range(3))
def test_nearest_part_points_kernel_matches_torch(seed):
    """``_nearest_part_points`` = the plain torch search, bit for bit: ties (duplicate points, clamped depths),
    parts with no clicks and with no points, a row with no valid clicks, several row blocks, NaN points."""
    import torch

    from hoi.objpose import clicks as op

    rng = np.random.default_rng(seed)
    sizes = [700, 1, 0, 45, 300, 2]  # part 2 has no points (and no clicks)
    prob, slices = _search_problem(rng, sizes, nan_point=seed == 2)
    N, M = 40, 11
    R, t, s, Kr, uv, lab, valid = _search_rows(rng, N, M, [0, 1, 3, 4])  # part 5: no clicks
    step = 7  # several blocks of rows
    ref = _torch_nearest(prob.points32, slices, R, t, s, Kr, uv, lab, valid, step)
    got = np.zeros((N, M), dtype=np.int64)
    f32 = [np.ascontiguousarray(x.to(torch.float32).numpy()) for x in (s, t, Kr)]
    uv32 = uv.to(torch.float32).numpy()
    for a in range(0, N, step):
        E = torch.einsum("pj,nij->npi", prob.points32, R[a : a + step].to(torch.float32))
        op._nearest_part_points(
            np.ascontiguousarray(E.permute(1, 0, 2).numpy()),
            *f32,
            np.ascontiguousarray(uv32[..., 0]),
            np.ascontiguousarray(uv32[..., 1]),
            lab.numpy(),
            valid.numpy(),
            prob.bounds,
            a,
            got,
        )
    np.testing.assert_array_equal(got, ref)
    assert not got[0].any()  # invalid clicks keep index 0
    if seed < 2:  # end to end (no NaN points): the matched points and their float64 distances
        D = op._Data(s, Kr, uv, lab, valid)
        op_step = op._MATCH_BLOCK // (4 * prob.points32.shape[0])
        d2, X_obj = op._match_points(prob, R, t, D)
        ref_all = _torch_nearest(prob.points32, slices, R, t, s, Kr, uv, lab, valid, op_step)
        X_ref = prob.points[torch.as_tensor(ref_all)]
        assert torch.equal(X_obj, X_ref)
        assert torch.equal(d2, op._fixed_d2(X_ref, R, t, D))


def test_nearest_part_points_kernel_part_without_points():
    """A valid click whose part has no points is left alone (index 0)."""
    import torch

    from hoi.objpose import clicks as op

    rng = np.random.default_rng(7)
    prob, _ = _search_problem(rng, [30, 0, 20])
    N, M = 3, 4
    R, t, s, Kr, uv, lab, valid = _search_rows(rng, N, M, [0, 1, 2])
    lab[2] = torch.tensor([1, 1, 2, 0])
    valid[2] = True
    D = op._Data(s, Kr, uv, lab, valid)
    _, X_obj = op._match_points(prob, R, t, D)
    assert torch.equal(X_obj[2, :2], prob.points[[0, 0]])
    assert (X_obj[2, 2] == prob.points[30:]).all(-1).any()  # the other parts are matched as usual
    assert (X_obj[2, 3] == prob.points[:30]).all(-1).any()


@pytest.mark.parametrize("seed", range(3))
def test_nearest_pixels_kernel_matches_numpy(seed):
    """``_nearest_pixels`` = ``((c[:, None] - pix[None]) ** 2).sum(-1).argmin(1)``, bit for bit: pixel
    centres and clicks on a half-pixel grid (many exact ties), one pixel, NaN clicks."""
    from hoi.objpose import clicks as op

    rng = np.random.default_rng(seed)
    pix = np.stack([rng.integers(0, 40, 300) + 0.5, rng.integers(0, 30, 300) + 0.5], 1)
    c = rng.integers(0, 80, size=(25, 2)) * 0.5
    c[3] = np.nan
    c[4, 1] = np.nan
    for p in (pix, pix[:1], np.ascontiguousarray(pix[::-1])):
        ref = ((c[:, None, :] - p[None]) ** 2).sum(-1).argmin(1)
        np.testing.assert_array_equal(op._nearest_pixels(c, p[:, 0].copy(), p[:, 1].copy()), ref)
    assert op._nearest_pixels(c[:0], pix[:, 0].copy(), pix[:, 1].copy()).shape == (0,)
