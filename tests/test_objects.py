"""Tests of hoi.objects: templates, specs, symmetry, articulation."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial.transform import Rotation

import hoi.objects as objects
from hoi.objects import (
    CATEGORIES,
    Symmetry,
    build_template,
    load_template,
    rotation_error_deg,
    spec_path,
    symmetric_rotations,
)
from hoi.objects.symmetry import axis_angle_matrix

# Independent real-world facts (from the brief / the objects), not read from the specs.
# category -> (long axis index or None, real length in m, keypoint count)
REAL = {
    "barbell": (0, 2.2, 4),
    "baseball_bat": (1, 0.84, 2),
    "basketball": (None, 0.24, 1),
    "bicycle": (2, 1.7, 10),
    "cello": (1, 1.2, 14),
    "skateboard": (2, 0.8, 8),
    "tennis_racket": (1, 0.68, 7),
    "violin": (1, 0.6, 14),
}
SYMMETRIC_DISCRETE = {"barbell", "skateboard", "tennis_racket"}
CONTINUOUS = {"barbell": [1, 0, 0], "baseball_bat": [0, 1, 0]}
ASYMMETRIC = {"bicycle", "cello", "violin"}


def _rand_rot(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


def _scipy_angle_deg(R1, R2):
    return np.degrees((Rotation.from_matrix(R1).inv() * Rotation.from_matrix(R2)).magnitude())


@pytest.fixture(scope="module", params=CATEGORIES)
def tmpl(request):
    return load_template(request.param)


# ----------------------------------------------------------------------------- geometry
def test_categories():
    assert CATEGORIES == tuple(sorted(REAL))
    for c in CATEGORIES:
        assert spec_path(c).is_file()


def test_mesh_is_closed_volume_at_real_size(tmpl):
    axis, length, k = REAL[tmpl.name]
    m = tmpl.to_trimesh()
    assert m.is_watertight and m.is_winding_consistent and m.is_volume
    assert m.volume > 0
    assert 400 <= tmpl.num_vertices <= 3000
    assert tmpl.vertices.dtype == np.float64 and tmpl.faces.dtype == np.int64
    assert tmpl.vertices.shape == (tmpl.num_vertices, 3) and tmpl.faces.shape[1] == 3
    assert tmpl.num_keypoints == k == len(tmpl.keypoint_vertex_sets)
    ext = tmpl.vertices.max(0) - tmpl.vertices.min(0)
    if axis is None:
        assert np.allclose(ext, length, rtol=0.1)
    else:
        assert int(np.argmax(ext)) == axis  # the documented canonical long axis
        assert abs(ext[axis] - length) <= 0.1 * length
    assert abs(tmpl.typical_size - ext.max()) <= 0.05 * ext.max()
    # origin at the bounding-box centre
    assert np.allclose(tmpl.vertices.max(0) + tmpl.vertices.min(0), 0, atol=1e-9)


def test_specific_dimensions():
    bb = load_template("barbell")
    assert abs(bb.extents[1] - 0.45) < 0.02 and abs(bb.extents[2] - 0.45) < 0.02  # plates
    bike = load_template("bicycle")
    wheel = bike.vertices[bike.part_vertices("rear_wheel")]
    assert abs((wheel[:, 1].max() - wheel[:, 1].min()) - 0.68) < 0.03  # 700c tyre
    assert 0.85 < bike.extents[1] < 1.15  # height
    ball = load_template("basketball")
    r = np.linalg.norm(ball.vertices, axis=1)
    assert np.allclose(r, 0.12, atol=1e-6)


def test_rigid_bodies_are_single_connected_shells(tmpl):
    F = tmpl.faces
    n = tmpl.num_vertices
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    ncomp, lab = connected_components(g, directed=False)
    nbodies = 1 + len(tmpl.articulation)
    assert ncomp == nbodies  # no floating parts
    for b in range(nbodies):
        assert len(np.unique(lab[tmpl.vertex_body == b])) == 1


@pytest.mark.slow
def test_deterministic_across_processes():
    code = textwrap.dedent(
        """
        import hashlib
        from hoi.objects import load_template
        t = load_template("skateboard")
        print(hashlib.sha1(t.vertices.tobytes() + t.faces.tobytes()).hexdigest())
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    t = load_template("skateboard")
    assert out.stdout.strip() == hashlib.sha1(t.vertices.tobytes() + t.faces.tobytes()).hexdigest()


def test_cached_and_read_only():
    a = load_template("violin")
    assert load_template("violin") is a
    with pytest.raises(ValueError):
        a.vertices[0, 0] = 1.0
    v = a.vertices_at()
    v[0, 0] = 1.0  # a writable copy
    assert a.vertices[0, 0] != 1.0


# ----------------------------------------------------------------------------- keypoints
def test_keypoints_are_means_of_vertex_sets(tmpl):
    V = tmpl.vertices
    kp = tmpl.keypoints
    assert kp.shape == (tmpl.num_keypoints, 3)
    for k, idx in enumerate(tmpl.keypoint_vertex_sets):
        assert idx.dtype == np.int64 and len(idx) > 0 and len(np.unique(idx)) == len(idx)
        assert idx.min() >= 0 and idx.max() < len(V)
        s = np.zeros(3)
        for i in idx:  # naive recomputation
            s += V[i]
        assert np.allclose(kp[k], s / len(idx), atol=1e-12)
    assert np.allclose(tmpl.keypoint_weights() @ V, kp)
    assert len(set(tmpl.keypoint_names)) == tmpl.num_keypoints
    assert all(p in tmpl.part_names for p in tmpl.keypoint_parts)


def test_keypoints_lie_on_or_in_the_object(tmpl):
    m = tmpl.to_trimesh()
    kp = tmpl.keypoints
    lo, hi = tmpl.vertices.min(0) - 1e-3, tmpl.vertices.max(0) + 1e-3
    assert np.all((kp >= lo) & (kp <= hi))
    _, dist, _ = trimesh.proximity.closest_point(m, kp)
    inside = m.contains(kp)
    assert np.all((dist < 0.03) | inside), dict(zip(tmpl.keypoint_names, dist))
    # keypoints are distinct points
    d = np.linalg.norm(kp[:, None] - kp[None], axis=-1) + np.eye(len(kp))
    assert d.min() > 0.01


def test_keypoint_semantics():
    bat = load_template("baseball_bat")
    knob, barrel = bat.keypoints
    assert knob[1] < -0.4 and barrel[1] > 0.4
    bike = load_template("bicycle")
    kp = dict(zip(bike.keypoint_names, bike.keypoints))
    assert kp["front_wheel_center"][2] > kp["rear_wheel_center"][2] + 0.9  # wheelbase ~1 m
    assert kp["handlebar_left"][0] > 0.25 > -0.25 > kp["handlebar_right"][0]
    assert kp["saddle_nose"][1] > kp["bottom_bracket"][1] + 0.5
    sk = load_template("skateboard")
    kp = dict(zip(sk.keypoint_names, sk.keypoints))
    assert kp["nose"][2] > 0.35 and kp["tail"][2] < -0.35
    assert kp["wheel_front_left"][0] > 0 and kp["wheel_front_left"][2] > 0


# ----------------------------------------------------------------------------- parts / contact
def test_parts_and_contact_regions(tmpl):
    n = tmpl.num_vertices
    assert tmpl.vertex_part.shape == (n,)
    assert tmpl.vertex_part.min() >= 0 and tmpl.vertex_part.max() < len(tmpl.part_names)
    assert tmpl.face_part.shape == (len(tmpl.faces),)
    seen = np.zeros(n, dtype=int)
    for p in tmpl.part_names:
        idx = tmpl.part_vertices(p)
        assert len(idx) > 0 and idx.min() >= 0 and idx.max() < n
        assert len(tmpl.part_faces(p)) > 0
        seen[idx] += 1
    assert np.all(seen == 1)  # the parts partition the vertices
    with pytest.raises(ValueError, match="unknown part"):
        tmpl.part_vertices("no_such_part")
    assert len(tmpl.contact_regions) >= 1
    for name, idx in tmpl.contact_regions.items():
        assert len(idx) > 0 and idx.min() >= 0 and idx.max() < n, name
        assert len(np.unique(idx)) == len(idx)


def test_contact_region_semantics():
    sk = load_template("skateboard")
    top = sk.vertices[sk.contact_regions["deck_top"]]
    deck = sk.vertices[sk.part_vertices("deck")]
    assert top[:, 1].min() > np.median(deck[:, 1]) - 0.01  # the top face, not the bottom
    assert len(top) > 50  # dense enough for a min-distance contact loss
    bike = load_template("bicycle")
    hb = bike.keypoints[bike.keypoint_names.index("handlebar_left")]
    grip = bike.vertices[bike.contact_regions["grip_left"]]
    assert np.linalg.norm(grip - hb, axis=1).max() < 0.15
    bat = load_template("baseball_bat")
    h = bat.vertices[bat.contact_regions["handle"]]
    assert np.linalg.norm(h[:, [0, 2]], axis=1).max() < 0.02  # the thin end
    rk = load_template("tennis_racket")
    h = rk.vertices[rk.contact_regions["handle"]]
    assert h[:, 1].max() < rk.vertices[:, 1].min() + 0.25


# ----------------------------------------------------------------------------- symmetry
def test_symmetry_kinds():
    kinds = {c: load_template(c).symmetry.kind for c in CATEGORIES}
    assert kinds == {
        "barbell": "continuous+discrete",
        "baseball_bat": "continuous",
        "basketball": "spherical",
        "bicycle": "none",
        "cello": "none",
        "skateboard": "discrete",
        "tennis_racket": "discrete",
        "violin": "none",
    }
    for c, ax in CONTINUOUS.items():
        assert np.allclose(np.abs(load_template(c).symmetry.axis), ax)


def test_rotation_error_zero_for_symmetric_twins(tmpl):
    sym = tmpl.symmetry
    R = _rand_rot(20, 1)
    for S in sym.rotations:
        assert np.allclose(rotation_error_deg(R @ S, R, sym), 0, atol=1e-5)
        assert np.allclose(rotation_error_deg(R, R @ S, sym), 0, atol=1e-5)
    if sym.axis is not None:
        C = axis_angle_matrix(sym.axis, np.linspace(0, 2 * np.pi, 20))
        assert np.allclose(rotation_error_deg(R @ C @ sym.rotations[-1], R, sym), 0, atol=1e-5)
    if sym.spherical:
        assert np.allclose(rotation_error_deg(_rand_rot(20, 2), R, sym), 0)
    elif tmpl.name in ASYMMETRIC:
        Rp = _rand_rot(20, 3)
        assert np.allclose(rotation_error_deg(Rp, R, sym), _scipy_angle_deg(Rp, R), atol=1e-6)
        assert rotation_error_deg(Rp, R, sym).min() > 1.0
    else:
        # a generic perturbation is not a twin
        Rp = R @ axis_angle_matrix([0.6, 0.0, 0.8], 0.5)
        assert np.all(rotation_error_deg(Rp, R, sym) > 1.0)


@pytest.mark.slow
def test_rotation_error_matches_brute_force():
    Rp, Rt = _rand_rot(12, 4), _rand_rot(12, 5)
    th = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
    for c in ("barbell", "baseball_bat"):
        sym = load_template(c).symmetry
        C = axis_angle_matrix(sym.axis, th)  # (3600, 3, 3)
        got = rotation_error_deg(Rp, Rt, sym)
        for i in range(len(Rp)):
            best = np.inf
            for S in sym.rotations:
                alts = Rt[i] @ S @ C
                best = min(best, _scipy_angle_deg(np.broadcast_to(Rp[i], alts.shape), alts).min())
            assert abs(got[i] - best) < 0.06, (c, got[i], best)
        assert np.all(got <= _scipy_angle_deg(Rp, Rt) + 1e-9)
    for c in ("skateboard", "tennis_racket"):
        sym = load_template(c).symmetry
        brute = np.min([_scipy_angle_deg(Rp, Rt @ S) for S in sym.rotations], axis=0)
        assert np.allclose(rotation_error_deg(Rp, Rt, sym), brute, atol=1e-6)


def test_rotation_error_shapes_and_torch():
    sym = load_template("barbell").symmetry
    Rp = _rand_rot(6, 6).reshape(2, 3, 3, 3)
    Rt = _rand_rot(1, 7)[0]
    e = rotation_error_deg(Rp, Rt, sym)
    assert e.shape == (2, 3)
    assert rotation_error_deg(Rt, Rt).shape == ()
    assert abs(float(rotation_error_deg(Rt, Rt))) < 1e-6
    torch = pytest.importorskip("torch")
    et = rotation_error_deg(torch.as_tensor(Rp), torch.as_tensor(Rt), sym)
    assert isinstance(et, torch.Tensor) and np.allclose(et.numpy(), e, atol=1e-6)
    Rq = torch.as_tensor(Rp, dtype=torch.float64).requires_grad_(True)
    rotation_error_deg(Rq, torch.as_tensor(Rt), sym).sum().backward()
    assert torch.isfinite(Rq.grad).all()


def test_symmetric_rotations(tmpl):
    sym = tmpl.symmetry
    R = _rand_rot(4, 8)
    alts = symmetric_rotations(R, sym, n_continuous=12)
    if sym.spherical:
        assert alts.shape == (4, 1, 3, 3)
        return
    n = sym.order * (12 if sym.axis is not None else 1)
    assert alts.shape == (4, n, 3, 3)
    assert np.allclose(alts[:, 0], R)
    assert np.allclose(rotation_error_deg(alts, R[:, None], sym), 0, atol=1e-5)
    # the alternatives are distinct rotations when the symmetry is non-trivial
    if n > 1:
        assert _scipy_angle_deg(alts[0, 0], alts[0, 1]) > 1.0
    torch = pytest.importorskip("torch")
    at = symmetric_rotations(torch.as_tensor(R), sym, n_continuous=12)
    assert np.allclose(at.numpy(), alts)


def test_keypoint_permutations_follow_symmetry(tmpl):
    sym, kp, P = tmpl.symmetry, tmpl.keypoints, tmpl.keypoint_permutations
    assert P.shape == (sym.order, tmpl.num_keypoints)
    assert np.array_equal(P[0], np.arange(tmpl.num_keypoints))
    for S, perm in zip(sym.rotations, P):
        assert sorted(perm) == list(range(tmpl.num_keypoints))
        assert np.abs(kp @ S.T - kp[perm]).max() < 0.005
    if tmpl.name in SYMMETRIC_DISCRETE:
        assert sym.order == 2 and not np.array_equal(P[1], P[0])
    if sym.axis is not None:
        for th in (0.3, 1.7, 4.0):
            assert np.abs(kp @ axis_angle_matrix(sym.axis, th).T - kp).max() < 0.005


def test_mesh_is_invariant_under_its_symmetry(tmpl):
    sym = tmpl.symmetry
    m = tmpl.to_trimesh()
    Rs = list(sym.rotations[1:])
    if sym.axis is not None:
        Rs.append(axis_angle_matrix(sym.axis, 0.37))
    if sym.spherical:
        Rs.append(_rand_rot(1, 9)[0])
    for S in Rs:
        _, d, _ = trimesh.proximity.closest_point(m, tmpl.vertices @ S.T)
        assert d.max() < 0.002
    if tmpl.name in ASYMMETRIC:  # and a half-turn about the long axis is not a symmetry
        _, d, _ = trimesh.proximity.closest_point(m, tmpl.vertices @ axis_angle_matrix([0, 1, 0], np.pi).T)
        assert d.max() > 0.02


def test_symmetry_dataclass_validation():
    with pytest.raises(ValueError):
        Symmetry(rotations=np.stack([axis_angle_matrix([0, 0, 1], 1.0)]), names=("x",))
    with pytest.raises(ValueError):  # a finite element must map the axis to +-axis
        Symmetry(
            rotations=np.stack([np.eye(3), axis_angle_matrix([0, 0, 1], 1.0)]),
            names=("identity", "z"),
            axis=[1, 0, 0],
        )


# ----------------------------------------------------------------------------- articulation
def test_bicycle_steering():
    bike = load_template("bicycle")
    art = bike.articulation["steer"]
    assert np.array_equal(bike.vertices_at(steer=0.0), bike.vertices)
    front = np.concatenate([bike.part_vertices(p) for p in ("fork", "front_wheel", "stem", "handlebar")])
    assert np.array_equal(np.sort(front), np.sort(art.vertex_indices))
    rear = np.setdiff1d(np.arange(bike.num_vertices), front)
    V0, V1 = bike.vertices, bike.vertices_at(steer=0.3)
    assert np.array_equal(V1[rear], V0[rear])
    p, d = art.axis_point, art.axis_direction

    def dist_to_axis(X):
        r = X - p
        return np.linalg.norm(r - (r @ d)[:, None] * d, axis=1)

    assert np.allclose(dist_to_axis(V1[front]), dist_to_axis(V0[front]), atol=1e-9)
    assert np.allclose((V1[front] - p) @ d, (V0[front] - p) @ d, atol=1e-9)
    ref = Rotation.from_rotvec(0.3 * d).apply(V0[front] - p) + p  # independent rotation
    assert np.allclose(V1[front], ref, atol=1e-9)
    k = bike.keypoint_names.index("front_wheel_center")
    moved = np.linalg.norm(bike.keypoints_at(steer=0.3)[k] - bike.keypoints[k])
    assert moved > 0.005
    kr = bike.keypoint_names.index("rear_wheel_center")
    assert np.allclose(bike.keypoints_at(steer=0.3)[kr], bike.keypoints[kr])
    # positive steer turns the front wheel towards +X (left)
    fw = bike.vertices_at(steer=0.3)[bike.part_vertices("front_wheel")]
    assert fw[:, 0].max() - fw[:, 0].min() > 0.1
    hl = bike.keypoint_names.index("handlebar_left")
    assert bike.keypoints_at(steer=0.3)[hl][2] < bike.keypoints[hl][2]  # left grip pulled back
    # the steered mesh is still watertight
    assert bike.to_trimesh(steer=0.3).is_watertight
    with pytest.raises(ValueError, match="unknown articulation"):
        bike.vertices_at(pedal=1.0)
    with pytest.raises(ValueError, match="outside limits"):
        bike.vertices_at(steer=3.0)


def test_no_articulation_elsewhere():
    for c in CATEGORIES:
        t = load_template(c)
        if c != "bicycle":
            assert len(t.articulation) == 0
            assert np.array_equal(t.vertices_at(), t.vertices)
            with pytest.raises(ValueError):
                t.vertices_at(steer=0.1)


# ----------------------------------------------------------------------------- errors / specs
def test_unknown_category():
    with pytest.raises(ValueError, match="frisbee") as ei:
        load_template("frisbee")
    assert "basketball" in str(ei.value)
    with pytest.raises(ValueError):
        spec_path("frisbee")


GOOD_SPEC = """
name: dumbbell
typical_size: 0.40
primitives:
  - {type: cylinder, part: handle, start: [-0.15, 0, 0], end: [0.15, 0, 0], radius: 0.015,
     length_segments: 6}
  - {type: sphere, part: bell_left, mirror: x, mirror_part: bell_right, radius: 0.06,
     center: [0.15, 0, 0], subdivisions: 2}
keypoints:
  - {name: left, select: {parts: [bell_left]}}
  - {name: right, select: {parts: [bell_right]}}
contact_regions:
  grip: {parts: [handle]}
symmetry:
  type: rotational
  axis: [1, 0, 0]
  elements:
    - {name: flip, axis: [0, 0, 1], angle_deg: 180, keypoint_permutation: [1, 0]}
"""


def _write(tmp_path, text, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_generic_builder_on_a_new_spec(tmp_path):
    t = build_template(_write(tmp_path, GOOD_SPEC))
    assert t.name == "dumbbell" and t.to_trimesh().is_watertight
    assert np.allclose(t.extents, [0.42, 0.12, 0.12], atol=2e-3)
    assert np.allclose(t.keypoints, [[0.15, 0, 0], [-0.15, 0, 0]], atol=1e-3)
    assert t.symmetry.kind == "continuous+discrete"


@pytest.mark.parametrize(
    "old,new,match",
    [
        ("typical_size: 0.40\n", "", r"typical_size.*missing"),
        ("type: sphere", "type: cone", r"primitives\[1\]\.type.*cone"),
        ("radius: 0.06", "radius: -0.06", r"primitives\[1\]\.radius"),
        ("parts: [bell_right]", "parts: [bell_middle]", r"keypoints\[1\]\.select\.parts.*bell_middle"),
        ("keypoint_permutation: [1, 0]", "keypoint_permutation: [0, 0]", r"keypoint_permutation"),
        ("keypoint_permutation: [1, 0]", "keypoint_permutation: [0, 1]", r"not consistent"),
        (
            "grip: {parts: [handle]}",
            "grip: {parts: [handle], box: {min: [1, null, null], max: [2, null, null]}}",
            r"contact_regions\.grip.*no vertices",
        ),
        ("length_segments: 6}", "length_segments: 6, colour: red}", r"primitives\[0\]\.colour.*unknown field"),
        ("type: rotational", "type: helical", r"symmetry\.type"),
        ("  axis: [1, 0, 0]\n  elements", "  axis: [0, 1, 0]\n  elements", r"symmetry"),
        ("primitives:", "primitives: [\n", r"invalid YAML"),
    ],
)
def test_malformed_spec_raises(tmp_path, old, new, match):
    assert old in GOOD_SPEC
    p = _write(tmp_path, GOOD_SPEC.replace(old, new, 1), "bad.yaml")
    with pytest.raises(ValueError, match=match) as ei:
        build_template(p)
    assert "bad.yaml" in str(ei.value)


def test_spec_dict_and_errors_are_spec_errors(tmp_path):
    import yaml

    d = yaml.safe_load(GOOD_SPEC)
    del d["primitives"][0]["part"]
    with pytest.raises(objects.SpecError, match=r"<mine>: primitives\[0\]\.part"):
        build_template(d, source="<mine>")
    with pytest.raises(ValueError, match="cannot read"):
        build_template(tmp_path / "missing.yaml")
