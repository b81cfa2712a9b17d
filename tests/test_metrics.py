"""hoi.metrics: surface sampling, chamfer, Procrustes, per-frame errors, evaluate_fit and the summary tables."""

import copy
import json
import re

import numpy as np
import pandas as pd
import pytest
import trimesh
from scipy.spatial.transform import Rotation
from test_body import _write_tiny_smpl  # the tiny SMPL model file helper (tests/ is on sys.path)

from hoi.body import build_body_model
from hoi.io import write_table
from hoi.metrics import (
    METRIC_KEYS,
    apply_similarity,
    chamfer_distance,
    evaluate_fit,
    frame_errors,
    mesh_chamfer,
    object_vertices,
    read_metric_records,
    sample_surface,
    similarity_procrustes,
    summary_markdown,
    summary_table,
    write_summary,
)
from hoi.objects import load_template


def _brute_chamfer(a, b):
    d = np.linalg.norm(a[:, None] - b[None], axis=-1)
    return d.min(1).mean() + d.min(0).mean()


def _random_similarity(rng):
    return (
        float(rng.uniform(0.5, 2.0)),
        Rotation.random(random_state=rng.integers(1 << 31)).as_matrix(),
        rng.normal(0, 1, 3),
    )


# ----------------------------------------------------------------------------- chamfer
@pytest.mark.parametrize("n,m", [(1, 1), (1, 9), (7, 13), (50, 20), (300, 200)])
def test_chamfer_matches_brute_force(n, m):
    rng = np.random.default_rng(n * 1000 + m)
    a, b = rng.normal(size=(n, 3)), 2.0 * rng.normal(size=(m, 3)) + 0.3
    assert chamfer_distance(a, b) == pytest.approx(_brute_chamfer(a, b), rel=1e-12, abs=1e-12)
    assert chamfer_distance(a, b) == pytest.approx(chamfer_distance(b, a), rel=1e-12)
    assert chamfer_distance(a, a) == 0.0
    assert chamfer_distance(b, b[rng.permutation(m)]) == 0.0


def test_chamfer_of_surface_samples_equals_the_median_split_trees_bit_for_bit():
    """The chamfer's trees split at sliding midpoints (faster on surface samples); the nearest distances, and so the
    chamfer, are those of scipy's default median-split tree, bit for bit, on a template's samples and a moved copy."""
    from scipy.spatial import cKDTree

    template = load_template("bicycle")
    rng = np.random.default_rng(3)
    a = sample_surface(template.vertices, template.faces, 3000, rng)
    for shift in (0.0, 0.01, 0.3):
        b = sample_surface(template.vertices + shift, template.faces, 2000, rng)
        median = float(cKDTree(b).query(a, k=1)[0].mean() + cKDTree(a).query(b, k=1)[0].mean())
        assert chamfer_distance(a, b) == median


def test_chamfer_is_not_squared_and_sums_both_directions():
    a = np.zeros((1, 3))
    b = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 5.0]])
    # a->b: 3; b->a: mean(3, 5) = 4
    assert chamfer_distance(a, b) == pytest.approx(7.0)


# ----------------------------------------------------------------------------- sampling
def test_sample_surface_lies_on_box_with_area_proportional_sides():
    ext = np.array([1.0, 2.0, 3.0])
    box = trimesh.creation.box(extents=ext)
    p = sample_surface(box.vertices, box.faces, 60000, np.random.default_rng(0))
    assert p.shape == (60000, 3) and p.dtype == np.float64
    rel = np.abs(p) / (ext / 2)
    assert rel.max() <= 1 + 1e-12
    np.testing.assert_allclose(rel.max(axis=1), 1.0, atol=1e-12)  # every point on a side
    side = np.argmax(rel, axis=1) * 2 + (p[np.arange(len(p)), np.argmax(rel, axis=1)] > 0)  # 6 sides
    counts = np.bincount(side, minlength=6)
    area = np.repeat([ext[1] * ext[2], ext[0] * ext[2], ext[0] * ext[1]], 2)
    expected = len(p) * area / area.sum()
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 20.5  # chi-square, 5 dof, p = 0.001


def test_sample_surface_on_irregular_tetrahedron_by_barycentric_reconstruction():
    v = np.array([[0.0, 0.0, 0.0], [2.0, 0.1, 0.0], [0.3, 1.0, 0.2], [0.2, 0.4, 1.5]])
    f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    p = sample_surface(v, f, 20000, np.random.default_rng(1))
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(n, axis=1)
    plane_d = np.abs(np.einsum("fd,nfd->nf", n / np.linalg.norm(n, axis=1, keepdims=True), p[:, None] - tri[:, 0]))
    face = plane_d.argmin(1)
    assert plane_d.min(1).max() < 1e-12
    # barycentric coordinates on the nearest face reconstruct the point and are all in [0, 1]
    e1, e2 = tri[face, 1] - tri[face, 0], tri[face, 2] - tri[face, 0]
    M = np.stack([e1, e2], -1)  # (n, 3, 2)
    uvs = np.einsum("nij,nj->ni", np.linalg.pinv(M), p - tri[face, 0])
    np.testing.assert_allclose(tri[face, 0] + np.einsum("nij,nj->ni", M, uvs), p, atol=1e-12)
    assert uvs.min() >= -1e-9 and uvs.sum(1).max() <= 1 + 1e-9
    counts = np.bincount(face, minlength=4)
    expected = len(p) * area / area.sum()
    assert ((counts - expected) ** 2 / expected).sum() < 16.3  # 3 dof, p = 0.001


def test_sample_surface_is_uniform_inside_a_triangle():
    """The sqrt trick: the corner triangle of half the size holds 1/4 of the samples (naive barycentrics: 1/2)."""
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    p = sample_surface(v, np.array([[0, 1, 2]]), 40000, np.random.default_rng(2))
    w0 = 1.0 - p[:, 0] - p[:, 1]
    for corner in (w0, p[:, 0], p[:, 1]):
        assert np.mean(corner > 0.5) == pytest.approx(0.25, abs=0.01)
    np.testing.assert_allclose(p.mean(0), v.mean(0), atol=0.005)


def test_sample_surface_reproducible():
    box = trimesh.creation.box()
    a = sample_surface(box.vertices, box.faces, 100, np.random.default_rng(5))
    b = sample_surface(box.vertices, box.faces, 100, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)


def test_mesh_chamfer_self_is_sampling_noise_decreasing_with_n():
    s = trimesh.creation.icosphere(subdivisions=3)
    noise = [
        np.mean([mesh_chamfer(s.vertices, s.vertices, s.faces, n, np.random.default_rng(k)) for k in range(3)])
        for n in (300, 3000, 30000)
    ]
    assert noise[0] > noise[1] > noise[2] > 0
    for n, c in zip((300, 3000, 30000), noise):  # planar Poisson process: ~ sqrt(area / n)
        assert 0.7 < c / np.sqrt(s.area / n) < 1.4


def test_mesh_chamfer_of_translated_sphere_grows_and_respects_bounds():
    s = trimesh.creation.icosphere(subdivisions=4)  # unit sphere
    n = 4000
    floor = np.sqrt(s.area / n)
    u = np.linspace(-1, 1, 200001)
    prev = 0.0
    for d in (0.02, 0.1, 0.3, 0.8):
        c = mesh_chamfer(s.vertices + [d, 0, 0], s.vertices, s.faces, n, np.random.default_rng(0))
        # points of one unit sphere to the other sphere surface, averaged over the sphere (cos uniform)
        lower = 2 * np.mean(np.abs(np.sqrt(1 + 2 * d * u + d * d) - 1)) - 0.005
        assert lower <= c <= 2 * d + 1.5 * floor
        assert c > prev
        prev = c


def test_mesh_chamfer_default_rng_is_reproducible():
    s = trimesh.creation.icosphere(subdivisions=1)
    assert mesh_chamfer(s.vertices, s.vertices, s.faces, 500) == mesh_chamfer(s.vertices, s.vertices, s.faces, 500)


# ----------------------------------------------------------------------------- Procrustes
def test_procrustes_recovers_a_similarity_exactly():
    rng = np.random.default_rng(0)
    for _ in range(5):
        X = rng.normal(size=(40, 3))
        s, R, t = _random_similarity(rng)
        s2, R2, t2 = similarity_procrustes(X, apply_similarity(X, s, R, t))
        assert s2 == pytest.approx(s, rel=1e-10)
        np.testing.assert_allclose(R2, R, atol=1e-10)
        np.testing.assert_allclose(t2, t, atol=1e-10)
        assert np.linalg.det(R2) == pytest.approx(1.0)


def test_procrustes_refuses_reflections_and_is_least_squares():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(30, 3)) * [3.0, 2.0, 1.0]
    Y = X * [1.0, 1.0, -1.0] + 0.01 * rng.normal(size=X.shape)  # the best orthogonal map is a reflection
    s, R, t = similarity_procrustes(X, Y)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    res = lambda s_, R_, t_: np.sum((apply_similarity(X, s_, R_, t_) - Y) ** 2)  # noqa: E731
    best = res(s, R, t)
    for _ in range(200):
        dR = Rotation.from_rotvec(0.05 * rng.normal(size=3)).as_matrix()
        assert best <= res(s * (1 + 0.05 * rng.normal()), dR @ R, t + 0.05 * rng.normal(size=3)) + 1e-12
    # noisy general case too
    X = rng.normal(size=(50, 3))
    s0, R0, t0 = _random_similarity(rng)
    Y = apply_similarity(X, s0, R0, t0) + 0.05 * rng.normal(size=X.shape)
    s, R, t = similarity_procrustes(X, Y)
    best = res(s, R, t)
    for _ in range(200):
        dR = Rotation.from_rotvec(0.02 * rng.normal(size=3)).as_matrix()
        assert best <= res(s * (1 + 0.02 * rng.normal()), dR @ R, t + 0.02 * rng.normal(size=3)) + 1e-12
    assert best <= res(s0, R0, t0)


# ----------------------------------------------------------------------------- frame_errors
def _body_mesh():
    m = trimesh.creation.icosphere(subdivisions=3)
    return np.array(m.vertices) * [0.25, 0.85, 0.15], np.array(m.faces)


def test_frame_errors_symmetry_translation_and_protocols():
    tpl = load_template("skateboard")
    assert tpl.symmetry.order == 2  # half-turn about Y
    body, bf = _body_mesh()
    R_true = Rotation.random(random_state=3).as_matrix()
    t_true = np.array([0.2, -0.6, 0.3])
    true_obj = object_vertices(tpl, R_true, t_true, 1.0, [0.0])
    n = 5000

    # symmetric twin: zero rotation error, same surface, exact translation error for a 10 cm offset
    R_twin = R_true @ tpl.symmetry.rotations[1]
    assert np.degrees(np.arccos((np.trace(R_twin.T @ R_true) - 1) / 2)) > 170
    off = np.array([0.06, 0.0, 0.08])
    twin = object_vertices(tpl, R_twin, t_true + off, 1.0, [0.0])
    e = frame_errors(
        body,
        body,
        bf,
        twin,
        true_obj,
        tpl.faces,
        R_twin,
        R_true,
        t_true + off,
        t_true,
        tpl.symmetry,
        np.random.default_rng(1),
        n,
    )
    assert set(e) == set(METRIC_KEYS)
    assert e["rotation_deg"] == pytest.approx(0.0, abs=1e-6)
    assert e["translation_cm"] == pytest.approx(10.0, rel=1e-12)
    e_none = frame_errors(
        body, body, bf, twin, true_obj, tpl.faces, R_twin, R_true, t_true, t_true, None, np.random.default_rng(1), n
    )
    assert e_none["rotation_deg"] == pytest.approx(180.0, abs=1e-6)
    twin0 = object_vertices(tpl, R_twin, t_true, 1.0, [0.0])
    e0 = frame_errors(
        body,
        body,
        bf,
        twin0,
        true_obj,
        tpl.faces,
        R_twin,
        R_true,
        t_true,
        t_true,
        tpl.symmetry,
        np.random.default_rng(1),
        n,
    )
    self_floor = 100 * mesh_chamfer(true_obj, true_obj, tpl.faces, n, np.random.default_rng(9))
    assert e0["wildhoi_object_cm"] < 1.3 * self_floor  # the twin's surface is the truth's
    assert e0["translation_cm"] == 0.0

    # BEHAVE protocol: a similarity transform of the whole reconstruction is aligned away, WildHOI is not
    s, R, t = 1.15, Rotation.from_rotvec([0.3, -0.5, 0.2]).as_matrix(), np.array([0.1, 0.2, -0.15])
    ident = frame_errors(
        body,
        body,
        bf,
        true_obj,
        true_obj,
        tpl.faces,
        R_true,
        R_true,
        t_true,
        t_true,
        tpl.symmetry,
        np.random.default_rng(2),
        n,
    )
    moved = frame_errors(
        apply_similarity(body, s, R, t),
        body,
        bf,
        apply_similarity(true_obj, s, R, t),
        true_obj,
        tpl.faces,
        R @ R_true,
        R_true,
        s * R @ t_true + t,
        t_true,
        tpl.symmetry,
        np.random.default_rng(2),
        n,
    )
    # the same random draws: the aligned samples of the moved prediction are those of the exact prediction
    assert moved["behave_smpl_cm"] == pytest.approx(ident["behave_smpl_cm"], rel=1e-6)
    assert moved["behave_object_cm"] == pytest.approx(ident["behave_object_cm"], rel=1e-6)
    assert ident["behave_smpl_cm"] == pytest.approx(ident["wildhoi_smpl_cm"], rel=1e-6)
    assert moved["wildhoi_smpl_cm"] > 5 * moved["behave_smpl_cm"]
    assert moved["wildhoi_object_cm"] > 5 * moved["behave_object_cm"]
    assert moved["rotation_deg"] > 30


def test_frame_errors_rejects_bad_inputs():
    tpl = load_template("skateboard")
    body, bf = _body_mesh()
    obj = np.asarray(tpl.vertices)
    ok = dict(
        pred_body=body,
        true_body=body,
        body_faces=bf,
        pred_obj=obj,
        true_obj=obj,
        obj_faces=tpl.faces,
        pred_R=np.eye(3),
        true_R=np.eye(3),
        pred_t=np.zeros(3),
        true_t=np.zeros(3),
        symmetry=tpl.symmetry,
        rng=np.random.default_rng(0),
        n_samples=100,
    )
    bad_t = np.zeros(3)
    bad_t[1] = np.nan
    for name, value in [
        ("pred_R", np.eye(3)[:, :2]),
        ("true_t", bad_t),
        ("pred_body", body[:-1]),
        ("pred_obj", obj[:, :2]),
        ("body_faces", bf + len(body)),
        ("true_obj", obj[:0]),
    ]:
        with pytest.raises(ValueError, match=name):
            frame_errors(**{**ok, name: value})
    with pytest.raises(ValueError, match="symmetry"):
        frame_errors(**{**ok, "symmetry": "none"})


# ----------------------------------------------------------------------------- evaluate_fit
@pytest.fixture(scope="module")
def tiny_body(tmp_path_factory):
    path = tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl"
    _write_tiny_smpl(path)
    return build_body_model("smpl", model_path=path)


def _truth(tpl, n_frames=3, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = tpl.articulation["steer"].limits
    return {
        "video": ["v0", "v0", "v1"][:n_frames],
        "frame_id": np.array([0, 4, 0][:n_frames], dtype=np.int64),
        "betas": 0.5 * rng.normal(size=(n_frames, 10)),
        "body_pose": 0.2 * rng.normal(size=(n_frames, 21, 3)),
        "obj_R": Rotation.random(n_frames, random_state=seed).as_matrix(),
        "obj_t": rng.normal(0, 0.3, (n_frames, 3)),
        "obj_scale": rng.uniform(0.9, 1.1, n_frames),
        "obj_articulation": rng.uniform(lo, hi, (n_frames, 1)),
    }


@pytest.mark.slow
def test_evaluate_fit_truth_equals_fit_and_translation_offset(tiny_body, tmp_path):
    tpl = load_template("bicycle")
    cols = _truth(tpl)
    write_table(tmp_path / "gt.parquet", cols, schema="gt", version=1)
    truth = pd.read_parquet(tmp_path / "gt.parquet")  # flat fixed-size list cells, as a real reader sees them
    assert np.asarray(truth["body_pose"].iloc[0]).shape == (63,)
    fit = truth.iloc[::-1].reset_index(drop=True).copy()  # another row order: rows are matched on keys
    for k in ("betas", "body_pose", "obj_R", "obj_t", "obj_scale", "obj_articulation"):
        fit[f"init_{k}"] = fit[k]
    fit["body_pose"] = [np.asarray(p).reshape(21, 3).tolist() for p in fit["body_pose"]]  # nested lists
    rows_of = lambda R: np.array(list(np.asarray(R).reshape(3, 3)) + [None], dtype=object)[:3]  # noqa: E731
    fit["obj_R"] = [rows_of(R) for R in fit["obj_R"]]  # object arrays of row arrays
    assert fit["obj_R"].iloc[0].dtype == object
    fit["init_obj_t"] = [np.asarray(t) + [0.0, 0.06, -0.08] for t in fit["obj_t"]]  # 10 cm off
    n = 4000
    rows, summary = evaluate_fit(fit, truth, tiny_body, tpl, seed=3, n_samples=n)
    assert list(rows["video"]) == ["v1", "v0", "v0"] and list(rows["frame_id"]) == [0, 4, 0]
    assert list(rows.columns) == ["video", "frame_id", *METRIC_KEYS, *(f"init_{k}" for k in METRIC_KEYS)]
    np.testing.assert_allclose(rows["rotation_deg"], 0.0, atol=1e-4)
    np.testing.assert_allclose(rows["translation_cm"], 0.0, atol=1e-9)
    np.testing.assert_allclose(rows["init_translation_cm"], 10.0, rtol=1e-9)
    area_body = trimesh.Trimesh(tiny_body.v_template_rest.numpy(), tiny_body.faces.numpy()).area
    assert (rows["wildhoi_smpl_cm"] < 1.5 * 100 * np.sqrt(area_body / n)).all()  # sampling noise only
    np.testing.assert_allclose(rows["behave_smpl_cm"], rows["wildhoi_smpl_cm"], rtol=1e-4)  # identity alignment
    # the same per-frame stream for the init: the body (unchanged) scores bit-identically, the object is worse
    np.testing.assert_array_equal(rows["init_wildhoi_smpl_cm"], rows["wildhoi_smpl_cm"])
    assert (rows["init_wildhoi_object_cm"] > rows["wildhoi_object_cm"] + 5).all()
    assert summary["frames"] == 3
    for k in METRIC_KEYS:
        assert summary["metrics"][k] == pytest.approx(rows[k].mean())
        assert summary["init_metrics"][k] == pytest.approx(rows[f"init_{k}"].mean())
    # reproducible per (seed, video, frame): another seed changes the samples, the same seed does not
    again, _ = evaluate_fit(fit.iloc[[1]], truth, tiny_body, tpl, seed=3, n_samples=n)
    assert again["wildhoi_smpl_cm"].iloc[0] == pytest.approx(rows["wildhoi_smpl_cm"].iloc[1], rel=1e-6)  # float32
    np.testing.assert_array_equal(evaluate_fit(fit, truth, tiny_body, tpl, seed=3, n_samples=n)[0], rows)
    other, _ = evaluate_fit(fit.iloc[[1]], truth, tiny_body, tpl, seed=4, n_samples=n)
    assert other["wildhoi_smpl_cm"].iloc[0] != pytest.approx(rows["wildhoi_smpl_cm"].iloc[1], rel=1e-4)
    # scoring one estimate alone gives exactly that estimate's numbers (the DAG scores the shared init once)
    for est, prefix in (("final", ""), ("init", "init_")):
        alone, summ = evaluate_fit(fit, truth, tiny_body, tpl, seed=3, n_samples=n, estimates=(est,))
        assert list(alone.columns) == ["video", "frame_id", *(prefix + k for k in METRIC_KEYS)]
        np.testing.assert_array_equal(alone[[prefix + k for k in METRIC_KEYS]], rows[[prefix + k for k in METRIC_KEYS]])
        assert summ["init_metrics" if est == "final" else "metrics"] is None
    with pytest.raises(ValueError, match="estimates"):
        evaluate_fit(fit, truth, tiny_body, tpl, estimates=("best",))


def test_evaluate_fit_errors(tiny_body):
    tpl = load_template("bicycle")
    truth = pd.DataFrame({k: list(v) for k, v in _truth(tpl).items()})
    fit = truth.copy()
    for k in ("betas", "body_pose", "obj_R", "obj_t", "obj_scale", "obj_articulation"):
        fit[f"init_{k}"] = fit[k]
    with pytest.raises(ValueError, match="v1/0"):
        evaluate_fit(fit, truth.iloc[:2], tiny_body, tpl, n_samples=100)
    with pytest.raises(ValueError, match="init_obj_R"):
        evaluate_fit(fit.drop(columns="init_obj_R"), truth, tiny_body, tpl, n_samples=100)
    with pytest.raises(ValueError, match="empty"):
        evaluate_fit(fit.iloc[:0], truth, tiny_body, tpl, n_samples=100)
    bad = fit.copy()
    bad["obj_t"] = [np.array([0.0, np.nan, 0.0])] * 3
    with pytest.raises(ValueError, match="fit.obj_t"):
        evaluate_fit(bad, truth, tiny_body, tpl, n_samples=100)
    bad = fit.copy()
    bad["obj_articulation"] = [np.array([0.1, 0.2])] * 3
    with pytest.raises(ValueError, match="v0/0.*articulation"):
        evaluate_fit(bad, truth, tiny_body, tpl, n_samples=100)
    with pytest.raises(ValueError, match="more than one row"):
        evaluate_fit(pd.concat([fit, fit.iloc[:1]]), truth, tiny_body, tpl, n_samples=100)


def test_object_vertices_follow_the_design_convention():
    tpl = load_template("bicycle")
    R, t, s = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix(), np.array([0.1, 0.0, 0.5]), 1.1
    np.testing.assert_allclose(object_vertices(tpl, R, t, s, [0.3]), s * tpl.vertices_at(steer=0.3) @ R.T + t)
    sk = load_template("skateboard")
    np.testing.assert_allclose(object_vertices(sk, R, t, s, [0.0]), s * sk.vertices @ R.T + t)
    with pytest.raises(ValueError, match="articulation"):
        object_vertices(sk, R, t, s, [0.2])


# ----------------------------------------------------------------------------- summary
CATS = ("bicycle", "cello")
METHODS = {  # name -> (lambda_prior, lambda_contact, interaction, m, supervision)
    "isolation": (0.0, 0.0, "wildhoi", 8, "2d-knn"),
    "contact": (0.0, 1.0, "wildhoi", 8, "2d-knn"),
    "prior": (0.1, 0.0, "wildhoi", 8, "2d-knn"),
    "ours": (1.0, 1.0, "wildhoi", 8, "2d-knn"),
    "phosa": (0.1, 1.0, "phosa", 8, "2d-knn"),
    "ours_m1": (1.0, 1.0, "wildhoi", 1, "2d-knn"),
    "ours_m4": (1.0, 1.0, "wildhoi", 4, "2d-knn"),
    "ours_3d": (1.0, 1.0, "wildhoi", 8, "3d"),
}


def _records():
    rng = np.random.default_rng(0)
    init = {c: {k: float(rng.uniform(1, 50)) for k in METRIC_KEYS} for c in CATS}
    out = []
    for name, (lp, lc, inter, m, sup) in METHODS.items():
        for c in CATS:
            out.append(
                {
                    "method": name,
                    "category": c,
                    "frames": int(rng.integers(5, 30)),
                    "settings": {
                        "lambda_prior": lp,
                        "lambda_contact": lc,
                        "interaction": inter,
                        "virtual_cameras": m,
                        "flow_supervision": sup,
                    },
                    "metrics": {k: float(rng.uniform(1, 50)) for k in METRIC_KEYS},
                    "init_metrics": dict(init[c]),
                }
            )
    return out


def _mean(records, method, key, group="metrics"):
    return np.mean([r[group][key] for r in records if r["method"] == method])


def _section(md, title):
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", md, flags=re.S | re.M)
    assert m, f"section {title!r} missing"
    return m.group(1)


def _table_rows(text):
    return {
        cells[0]: cells[1:]
        for cells in (
            [c.strip() for c in line.strip("|").split("|")]
            for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| Method")
        )
    }


def test_summary_table_rows_and_means():
    recs = _records()
    tab = summary_table(recs)
    assert len(tab) == len(METHODS) * (len(CATS) + 1)
    assert list(tab.columns[:9]) == ["method", "category", "frames", *METRIC_KEYS]
    assert {"lambda_prior", "lambda_contact", "interaction", "virtual_cameras", "flow_supervision"} <= set(tab.columns)
    mean = tab[(tab.method == "ours") & (tab.category == "mean")].iloc[0]
    for k in METRIC_KEYS:
        assert mean[k] == pytest.approx(_mean(recs, "ours", k))
        assert mean[f"init_{k}"] == pytest.approx(_mean(recs, "ours", k, "init_metrics"))
    assert mean["frames"] == sum(r["frames"] for r in recs if r["method"] == "ours")
    assert mean["virtual_cameras"] == 8 and mean["interaction"] == "wildhoi"
    one = tab[(tab.method == "phosa") & (tab.category == "cello")].iloc[0]
    rec = next(r for r in recs if r["method"] == "phosa" and r["category"] == "cello")
    assert one["translation_cm"] == rec["metrics"]["translation_cm"] and one["interaction"] == "phosa"
    with pytest.raises(ValueError, match="two records"):
        summary_table(recs + [copy.deepcopy(recs[0])])


def test_summary_markdown_sections_select_rows_by_settings():
    recs = _records()
    md = summary_markdown(recs)
    f = lambda x: f"{x:.2f}"  # noqa: E731
    main = _section(md, "Main comparison")
    main_table = main.split("### BEHAVE")[0]
    rows = _table_rows(main_table)
    assert list(rows) == ["init", "phosa", "ours"]
    assert rows["ours"] == [
        f(_mean(recs, "ours", k)) for k in ("wildhoi_smpl_cm", "wildhoi_object_cm", "rotation_deg", "translation_cm")
    ]
    assert rows["init"][3] == f(_mean(recs, "ours", "translation_cm", "init_metrics"))
    behave = _table_rows(main.split("### BEHAVE protocol")[1].split("###")[0])
    assert behave["phosa"] == [f(_mean(recs, "phosa", "behave_smpl_cm")), f(_mean(recs, "phosa", "behave_object_cm"))]
    per_cat = _table_rows(main.split("### Object translation per category (cm)")[1])
    assert set(per_cat) == {"init", *METHODS}
    rec = next(r for r in recs if r["method"] == "ours_m4" and r["category"] == "cello")
    assert per_cat["ours_m4"] == [
        next(f(r["metrics"]["translation_cm"]) for r in recs if r["method"] == "ours_m4" and r["category"] == c)
        for c in CATS
    ] + [f(_mean(recs, "ours_m4", "translation_cm"))]
    assert f(rec["metrics"]["translation_cm"]) in per_cat["ours_m4"]

    loss_text, paper_text = _section(md, "Loss ablation").split("Quoted from the paper")
    loss = _table_rows(loss_text)
    assert list(loss) == ["init", "isolation", "contact", "prior", "ours"]  # (prior, contact): ✗✗ ✗✓ ✓✗ ✓✓
    # the paper's table, as its text gives it (L_prior, L_contact, SMPL, Obj., Rot., Transl.)
    paper = [
        line.strip("|").split("|")
        for line in paper_text.splitlines()
        if line.startswith("| ✗") or line.startswith("| ✓")
    ]
    assert [[c.strip() for c in row] for row in paper] == [
        ["✗", "✗", "3.57", "1259.57", "7.12", "658.16"],
        ["✗", "✓", "3.71", "363.40", "6.47", "195.62"],
        ["✓", "✗", "4.36", "19.37", "10.26", "14.26"],
        ["✓", "✓", "4.43", "17.48", "10.12", "13.13"],
    ]
    tr = {m: _mean(recs, m, "translation_cm") for m in ("isolation", "contact", "prior", "ours")}
    as_paper = tr["ours"] < tr["prior"] < tr["contact"] < tr["isolation"]
    assert ("(as the paper's" if as_paper else "(not as the paper's") in loss_text
    # L_prior, L_contact and the method's own prior weight (a dash without the prior)
    assert [loss[m][:3] for m in ("isolation", "contact", "prior", "ours")] == [
        ["✗", "✗", "–"],
        ["✗", "✓", "–"],
        ["✓", "✗", f"{METHODS['prior'][0]:g}"],
        ["✓", "✓", f"{METHODS['ours'][0]:g}"],
    ]
    assert loss["prior"][3:] == [
        f(_mean(recs, "prior", k)) for k in ("wildhoi_smpl_cm", "wildhoi_object_cm", "rotation_deg", "translation_cm")
    ]

    cams_text = _section(md, "Virtual cameras")
    cams = _table_rows(cams_text)
    assert list(cams) == ["init", "ours_m1", "ours_m4", "ours"] and [cams[m][0] for m in list(cams)[1:]] == [
        "1",
        "4",
        "8",
    ]
    assert "16, 32" in cams_text  # the paper's missing m values are named

    sup_text = _section(md, "Supervision")
    sup = _table_rows(sup_text)
    assert list(sup) == ["init", "ours_3d", "ours"]
    assert sup["ours_3d"][0] == "3D" and sup["ours"][0] == "2D (KNN)"
    assert "Missing: 2D (GT grouping)" in sup_text

    # settings, not names, decide: rename the full method and make "ours" an m = 16 run
    renamed = copy.deepcopy(recs)
    for r in renamed:
        if r["method"] == "ours":
            r["method"] = "zebra"
        elif r["method"] == "ours_m4":
            r["method"], r["settings"]["virtual_cameras"] = "ours", 16
    md2 = summary_markdown(renamed)
    assert list(_table_rows(_section(md2, "Main comparison").split("### BEHAVE")[0])) == ["init", "phosa", "zebra"]
    assert list(_table_rows(_section(md2, "Virtual cameras"))) == ["init", "ours_m1", "zebra", "ours"]


def test_loss_ordering_names_the_order_and_whether_it_is_the_papers():
    from hoi.metrics.summary import loss_ordering

    paper = {(True, True): 13.1, (True, False): 14.3, (False, True): 195.6, (False, False): 658.2}
    assert loss_ordering(paper) == (
        "Ordering by object translation: both < prior only < contact only < isolation (as the paper's: "
        "both < prior only < contact only < isolation)."
    )
    swapped = {**paper, (True, False): 200.0}
    assert "both < contact only < prior only < isolation (not as the paper's" in loss_ordering(swapped)
    assert "not all four" in loss_ordering({(True, True): 1.0})


def test_summary_reference_is_the_configured_full_method():
    """A config whose full method uses m = 2 (the tiny test config) still has it in the main table."""
    recs = [r for r in _records() if r["method"] in ("phosa", "ours_m1", "ours")]
    md = summary_markdown(recs, {"virtual_cameras": 1})
    main = _table_rows(_section(md, "Main comparison").split("### BEHAVE")[0])
    assert list(main) == ["init", "phosa", "ours_m1"]
    assert "m = 1" in _section(md, "Main comparison") and "m = 1" in _section(md, "Supervision")
    assert list(_table_rows(_section(summary_markdown(recs), "Main comparison").split("### BEHAVE")[0])) == [
        "init",
        "phosa",
        "ours",
    ]


def test_summary_markdown_notes_missing_rows():
    recs = [r for r in _records() if r["method"] == "ours"]
    md = summary_markdown(recs)
    main = _section(md, "Main comparison")
    assert "Missing: a PHOSA-interaction method" in main and "| ours |" in main
    loss = _section(md, "Loss ablation")
    assert "Missing: prior ✗ contact ✗, prior ✗ contact ✓, prior ✓ contact ✗" in loss
    only_phosa = [r for r in _records() if r["method"] == "phosa"]
    md = summary_markdown(only_phosa)
    assert "Missing: the full method" in _section(md, "Main comparison")
    assert "|" not in _section(md, "Supervision")  # no rows: no table, only the note
    assert "Missing: 3D, 2D (GT grouping), 2D (KNN)" in _section(md, "Supervision")


def test_write_summary_and_read_records(tmp_path):
    recs = _records()
    paths = []
    for r in recs:
        p = tmp_path / "metrics" / r["method"] / f"{r['category']}.json"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(r))
        paths.append(p)
    back = read_metric_records(paths)
    assert back == recs
    write_summary(back, tmp_path / "metrics" / "summary.csv", tmp_path / "metrics" / "summary.md")
    assert (tmp_path / "metrics" / "summary.md").read_text(encoding="utf-8") == summary_markdown(recs)
    csv = pd.read_csv(tmp_path / "metrics" / "summary.csv")
    pd.testing.assert_frame_equal(csv, summary_table(recs), check_dtype=False)
    assert not list((tmp_path / "metrics").glob(".*tmp*"))

    broken = copy.deepcopy(recs[0])
    del broken["metrics"]["translation_cm"]
    bad = tmp_path / "bad" / "ours.json"
    bad.parent.mkdir()
    bad.write_text(json.dumps(broken))
    with pytest.raises(ValueError, match=r"ours\.json.*translation_cm"):
        read_metric_records([paths[0], bad])
    bad.write_text(json.dumps({k: v for k, v in recs[0].items() if k != "settings"}))
    with pytest.raises(ValueError, match=r"ours\.json.*settings"):
        read_metric_records([bad])
    bad.write_text("{not json")
    with pytest.raises(ValueError, match=r"ours\.json.*not valid JSON"):
        read_metric_records([bad])
    with pytest.raises(FileNotFoundError, match="nope.json"):
        read_metric_records([tmp_path / "nope.json"])


# ----------------------------------------------------------------------------- input validation
def test_bad_inputs_name_the_argument():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(5, 3))
    nan = a.copy()
    nan[2, 1] = np.nan
    with pytest.raises(ValueError, match="a must have shape"):
        chamfer_distance(a[:, :2], a)
    with pytest.raises(ValueError, match="b holds NaN"):
        chamfer_distance(a, nan)
    with pytest.raises(ValueError, match="a is empty"):
        chamfer_distance(a[:0], a)
    box = trimesh.creation.box()
    with pytest.raises(ValueError, match="faces"):
        sample_surface(box.vertices, box.faces + 100, 10, rng)
    with pytest.raises(ValueError, match="vertices holds NaN"):
        sample_surface(np.full((8, 3), np.nan), box.faces, 10, rng)
    with pytest.raises(ValueError, match="n must be a positive integer"):
        sample_surface(box.vertices, box.faces, 0, rng)
    with pytest.raises(ValueError, match="zero surface area"):
        sample_surface(np.zeros((8, 3)), box.faces, 10, rng)
    with pytest.raises(ValueError, match="pred_vertices"):
        mesh_chamfer(box.vertices[:-1], box.vertices, box.faces, 10, rng)
    with pytest.raises(ValueError, match="Y must have shape"):
        similarity_procrustes(a, a[:4])
    with pytest.raises(ValueError, match="X needs at least 3"):
        similarity_procrustes(a[:2], a[:2])
    with pytest.raises(ValueError, match="X: all points coincide"):
        similarity_procrustes(np.ones((4, 3)), a[:4])
    with pytest.raises(ValueError, match="R must have shape"):
        apply_similarity(a, 1.0, np.eye(2), np.zeros(3))


def test_prior_diagnosis_table_rows_and_measures():
    from hoi.metrics.summary import prior_diagnosis_markdown

    records = _records()
    ladder = ["ours", "nosuch", "isolation"]
    diag = []
    for i, c in enumerate(CATS):
        r = {"true_item_nll_median": 10.0 + i, "landscape_fixed": {}, "landscape_optimised": {}}
        for j, tag in enumerate(("landscape_fixed", "landscape_optimised")):
            r[tag] = {
                "median_abs_min_offset_cm": 5.0 * (i + 1) + j,
                "share_min_within_10cm": 0.5 - 0.1 * i,
                "median_rise_at_-50cm": 0.25 * i,
                "median_rise_at_+50cm": 0.5,
            }
        r["train_landscape_fixed"] = {"share_min_within_10cm": 0.2 * i}
        r["train_landscape_optimised"] = {"share_min_within_10cm": 0.1 + 0.2 * i}
        diag.append({"category": c, "flows": {"default": r}})
    md = prior_diagnosis_markdown(records, ladder, diag, {"ours": "the default"})
    lines = md.splitlines()
    by = {(r["method"], r["category"]): r for r in records}
    ours = [ln for ln in lines if ln.startswith("| ours |")][0].split(" | ")
    assert ours[1] == "the default"
    for k, c in enumerate(sorted(CATS)):
        assert ours[2 + k] == f"{by[('ours', c)]['metrics']['translation_cm']:.2f}"
    mean_t = sum(by[("ours", c)]["metrics"]["translation_cm"] for c in CATS) / len(CATS)
    assert ours[2 + len(CATS)] == f"{mean_t:.2f}"
    assert lines.index([ln for ln in lines if ln.startswith("| ours |")][0]) < lines.index(
        [ln for ln in lines if ln.startswith("| isolation |")][0]
    )  # ladder order
    assert "No records for: nosuch." in md
    mean_row = [ln for ln in lines if ln.startswith("| mean | default |")][0].split(" | ")
    n = len(CATS)
    assert mean_row[2] == f"{sum(10.0 + i for i in range(n)) / n:.2f}"
    assert mean_row[5] == f"{sum(5.0 * (i + 1) + 1 for i in range(n)) / n:.2f}"
    # the flows' own train frames: the mean of each category's share, cameras fixed / optimised
    fixed, opt = sum(0.2 * i for i in range(n)) / n, sum(0.1 + 0.2 * i for i in range(n)) / n
    assert mean_row[8].rstrip(" |") == f"{fixed:.2f} / {opt:.2f}"


def test_data_scale_table_and_figure(tmp_path):
    from hoi.metrics.summary import data_scale_figure, data_scale_markdown

    base = _records()
    recs = []
    for n, f in ((8, 1.0), (16, 0.5)):
        for r in base:
            if r["method"] in ("ours", "prior"):
                rr = {
                    **r,
                    "settings": {**r["settings"], "train_videos": n},
                    "metrics": {**r["metrics"], "translation_cm": r["metrics"]["translation_cm"] * f},
                }
                recs.append(rr)
    md = data_scale_markdown(recs)
    by = {(r["method"], r["category"]): r["metrics"]["translation_cm"] for r in base}
    row = [ln for ln in md.splitlines() if ln.startswith("| ours | mean |")][0].split(" | ")
    mean = sum(by[("ours", c)] for c in CATS) / len(CATS)
    assert row[2] == f"{mean:.2f}" and row[3].rstrip(" |") == f"{mean * 0.5:.2f}"
    assert "| 8 | 16 |" in md
    data_scale_figure(recs, tmp_path / "ds.png")
    assert (tmp_path / "ds.png").stat().st_size > 0
    with pytest.raises(ValueError, match="train_videos"):
        data_scale_markdown(base)


def test_behave_table_weights_frames_and_quotes_the_paper():
    """metrics/behave.md: per method the BEHAVE-protocol means over all test frames (a category weighs its frames),
    written out again here as a loop; rows labelled by settings; the paper's numbers in their own section."""
    from hoi.metrics import behave_markdown
    from hoi.metrics.summary import PAPER_BEHAVE

    records = [r for r in _records() if r["method"] in ("isolation", "phosa", "ours", "ours_3d")]
    for r in records:
        if r["method"] == "phosa":  # the fit table's reason, which the metrics record carries
            r["phosa_fine_skipped"] = f"no PHOSA part pairs for {r['category']}"
    md = behave_markdown(records, notes=["a note"])
    for c in sorted({r["category"] for r in records}):
        assert md.count(f"PHOSA (adapted): no PHOSA part pairs for {c}; its coarse and depth terms remain.") == 1
    rows = {ln.split("|")[2].strip(): ln for ln in md.splitlines() if ln.startswith("| ") and "`" in ln}
    for m, label, sup in (
        ("isolation", "isolation (no prior)", "-"),
        ("phosa", "PHOSA (adapted)", "-"),
        ("ours", "Ours", "2D (KNN)"),
        ("ours_3d", "Ours", "3D"),
    ):
        own = [r for r in records if r["method"] == m]
        want = []
        for key in ("behave_smpl_cm", "behave_object_cm"):
            total = frames = 0.0
            for r in own:
                total += r["metrics"][key] * r["frames"]
                frames += r["frames"]
            want.append(f"{total / frames:.2f}")
        cells = [c.strip() for c in rows[f"`{m}`"].strip("|").split("|")]
        assert cells == [label, f"`{m}`", sup, *want]
    first = [r for r in records if r["method"] == "isolation"]
    n = sum(r["frames"] for r in first)
    init = sum(r["init_metrics"]["behave_object_cm"] * r["frames"] for r in first) / n
    assert "| initial estimate | - | - |" in md and f"{init:.2f} |" in md
    quoted = md.split("## Quoted from the paper")[1]
    assert all(f"| {m} | {s} | {a:.2f} | {b:.2f} |" in quoted for m, s, a, b in PAPER_BEHAVE)
    assert "a note" in md.split("## Quoted")[0] and f"{n} test frames" in md


def test_the_test_frames_note_counts_frames_left_out_and_the_fallback():
    from hoi.metrics.summary import test_frames_note

    recs = [
        {"category": "cello", "frames": 20, "frames_skipped": {"not an interaction frame": 4}},
        {"category": "cello", "frames": 20, "frames_skipped": {"not an interaction frame": 4}},
        {"category": "basketball", "frames": 24, "frames_skipped": {}, "frame_selection": "every detected frame"},
    ]
    lines = test_frames_note(recs)
    assert "basketball 24, cello 20 (4 not an interaction frame)." in lines[0]
    assert "No test frame of basketball passed the interaction filter" in lines[-1]
    assert len(test_frames_note(recs[:2])) == 1
