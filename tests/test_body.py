import os
import pickle

import numpy as np
import pytest
import scipy.sparse as sp
import torch
import trimesh
from scipy.spatial.transform import Rotation

from hoi.body import SMPL_JOINT_NAMES, SMPL_PARENTS, build_body_model
from hoi.io.safe_pickle import UnsafePickleError

J = {n: i for i, n in enumerate(SMPL_JOINT_NAMES)}


# ---------------------------------------------------------------- Anny (embedded default)
def test_anny_rest_pose_is_a_t_pose_with_pelvis_at_origin(anny_body):
    out = anny_body(torch.zeros(1, 6), torch.zeros(1, 21, 3))
    j = out.joints[0]
    assert out.vertices.shape == (1, anny_body.num_vertices, 3) and out.joints.shape == (1, 22, 3)
    assert torch.allclose(j[0], torch.zeros(3), atol=1e-6)
    # SMPL axes: y up, x to the body's left, T-pose arms horizontal, legs vertical, mirror symmetric.
    assert j[J["head"], 1] > j[J["neck"], 1] > j[J["spine3"], 1] > 0 > j[J["l_knee"], 1] > j[J["l_ankle"], 1]
    assert j[J["l_wrist"], 0] > 0.45 and j[J["r_wrist"], 0] < -0.45
    assert abs(j[J["l_wrist"], 1] - j[J["l_shoulder"], 1]) < 0.02
    assert abs(j[J["l_ankle"], 0] - j[J["l_hip"], 0]) < 0.03
    mirrored = j[[J["r_wrist"], J["r_ankle"], J["r_shoulder"]]] * torch.tensor([-1.0, 1, 1])
    assert torch.allclose(j[[J["l_wrist"], J["l_ankle"], J["l_shoulder"]]], mirrored, atol=0.02)
    height = out.vertices[0, :, 1].max() - out.vertices[0, :, 1].min()
    assert 1.5 < height < 1.9


def _rotate_about(p, centre, rotvec):
    R = torch.as_tensor(Rotation.from_rotvec(rotvec).as_matrix(), dtype=torch.float32)
    return (p - centre) @ R.T + centre


def test_anny_pose_follows_smpl_kinematic_chain(anny_body):
    """A local rotation at a joint rotates its descendants rigidly about it, in world-aligned SMPL axes."""
    rest = anny_body(None, torch.zeros(1, 21, 3)).joints[0]
    for joint, child, rotvec in (
        ("l_shoulder", "l_wrist", [0.0, 0.0, 1.2]),
        ("r_elbow", "r_wrist", [0.0, -1.0, 0.3]),
        ("l_knee", "l_ankle", [1.3, 0.0, 0.0]),
        ("spine1", "head", [0.4, 0.2, 0.0]),
    ):
        pose = torch.zeros(1, 21, 3)
        pose[0, J[joint] - 1] = torch.tensor(rotvec)
        posed = anny_body(None, pose).joints[0]
        expected = _rotate_about(rest[J[child]], rest[J[joint]], rotvec)
        assert torch.allclose(posed[J[child]], expected, atol=2e-3), (joint, posed[J[child]], expected)
        assert torch.allclose(posed[J[joint]], rest[J[joint]], atol=1e-4)


def test_anny_global_orient_and_transl_closed_form(anny_body):
    g = torch.manual_seed(1)
    betas, pose = 0.5 * torch.randn(2, 6, generator=g), 0.2 * torch.randn(2, 21, 3, generator=g)
    orient, transl = torch.randn(2, 3, generator=g), torch.randn(2, 3, generator=g)
    local = anny_body(betas, pose)
    moved = anny_body(betas, pose, orient, transl)
    for b in range(2):
        R = torch.as_tensor(Rotation.from_rotvec(orient[b].numpy()).as_matrix(), dtype=torch.float32)
        assert torch.allclose(moved.vertices[b], local.vertices[b] @ R.T + transl[b], atol=1e-5)
        assert torch.allclose(moved.joints[b, 0], transl[b], atol=1e-5)


def test_anny_shape_changes_height(anny_body):
    tall = anny_body(torch.tensor([[0, 0, 0, 0, 3.0, 0]])).vertices[0, :, 1]
    short = anny_body(torch.tensor([[0, 0, 0, 0, -3.0, 0]])).vertices[0, :, 1]
    assert (tall.max() - tall.min()) > (short.max() - short.min()) + 0.1


def test_anny_finite_difference_gradients(anny_body):
    """Autograd against central differences on a few shape and pose parameters (float32, so loose)."""
    g = torch.Generator().manual_seed(2)
    w = torch.randn(anny_body.num_vertices, 3, generator=g)
    betas0, pose0 = 0.3 * torch.randn(1, 6, generator=g), 0.3 * torch.randn(1, 21, 3, generator=g)

    def f(betas, pose):
        out = anny_body(betas, pose)
        return (out.vertices[0] * w).sum() / 1000 + out.joints.sum()

    betas, pose = betas0.clone().requires_grad_(True), pose0.clone().requires_grad_(True)
    f(betas, pose).backward()
    eps = 1e-2
    for kind, idx in (
        ("betas", (0, 4)),
        ("betas", (0, 0)),
        ("pose", (0, 15, 2)),
        ("pose", (0, 3, 0)),
        ("pose", (0, 17, 1)),
    ):
        base = betas0 if kind == "betas" else pose0
        plus, minus = base.clone(), base.clone()
        plus[idx] += eps
        minus[idx] -= eps
        args_p = (plus, pose0) if kind == "betas" else (betas0, plus)
        args_m = (minus, pose0) if kind == "betas" else (betas0, minus)
        with torch.no_grad():
            fd = (f(*args_p) - f(*args_m)) / (2 * eps)
        ad = (betas.grad if kind == "betas" else pose.grad)[idx]
        assert abs(ad - fd) <= 0.03 * abs(fd) + 1e-2, (kind, idx, float(ad), float(fd))


def test_anny_parts_are_where_they_belong(anny_body):
    out = anny_body(None, None)
    v, j = out.vertices[0], out.joints[0]
    for part, joint in (
        ("left_hand", "l_wrist"),
        ("right_hand", "r_wrist"),
        ("left_foot", "l_ankle"),
        ("head", "head"),
    ):
        ids = anny_body.part_vertices(part)
        assert len(ids) > 50
        assert torch.linalg.norm(v[ids].mean(0) - j[J[joint]]) < 0.15, part
    back, front = v[anny_body.part_vertices("back")], v[anny_body.part_vertices("front")]
    assert back[:, 2].mean() < front[:, 2].mean()  # back is behind (-z), front ahead
    butt = v[anny_body.part_vertices("butt")]
    assert butt[:, 2].mean() < 0 and -0.3 < butt[:, 1].mean() < 0.1
    with pytest.raises(ValueError, match="unknown body part"):
        anny_body.part_vertices("tail")


def test_anny_bad_inputs(anny_body):
    with pytest.raises(ValueError, match="body_pose"):
        anny_body(None, torch.zeros(1, 20, 3))
    with pytest.raises(ValueError, match="NaN"):
        anny_body(torch.full((1, 6), float("nan")))
    with pytest.raises(ValueError, match="batch"):
        anny_body(torch.zeros(2, 6), torch.zeros(3, 21, 3))
    with pytest.raises(ValueError, match="unknown body model"):
        build_body_model("star")


# ---------------------------------------------------------------- SMPL through smplx, on a model file written here
SMPL_PARENTS_24 = list(SMPL_PARENTS) + [20, 21]
#: SMPL+H: the 22 body joints, then 15 joints per hand (5 fingers of 3), each finger chained from its wrist
SMPLH_PARENTS_52 = list(SMPL_PARENTS) + [
    p for wrist, first in ((20, 22), (21, 37)) for f in range(5) for p in (wrist, first + 3 * f, first + 3 * f + 1)
]


def _write_tiny_smpl(path, seed=0, parents=SMPL_PARENTS_24, hands=False):
    """A small model in the official SMPL .pkl layout (24 joints, chumpy-free arrays, sparse J_regressor); with
    ``parents=SMPLH_PARENTS_52, hands=True`` the SMPL+H layout (52 joints and the hand PCA arrays)."""
    rng = np.random.default_rng(seed)
    mesh = trimesh.creation.icosphere(subdivisions=2)
    v = np.array(mesh.vertices, dtype=np.float64) * np.array([0.3, 0.9, 0.2])
    V, J = len(v), len(parents)
    joints = np.array([[0, 0, 0]] + [[0.1 * np.sign(i % 2 - 0.5), -0.05 * (i % 24) + 0.5, 0] for i in range(1, J)])
    # J_regressor: each joint = weighted mean of its 4 nearest vertices
    rows, cols, vals = [], [], []
    for j, p in enumerate(joints):
        near = np.argsort(np.linalg.norm(v - p, axis=1))[:4]
        w = rng.random(4) + 0.5
        rows += [j] * 4
        cols += near.tolist()
        vals += (w / w.sum()).tolist()
    weights = rng.random((V, J)) ** 8
    weights /= weights.sum(1, keepdims=True)
    model = {
        "v_template": v,
        "shapedirs": 0.01 * rng.standard_normal((V, 3, 10)),
        "posedirs": 0.005 * rng.standard_normal((V, 3, 9 * (J - 1))),
        "J_regressor": sp.csc_matrix((vals, (rows, cols)), shape=(J, V)),
        "kintree_table": np.array([[4294967295] + list(parents[1:]), list(range(J))], dtype=np.int64),
        "weights": weights,
        "f": np.array(mesh.faces, dtype=np.uint32),
    }
    if hands:
        for side in "lr":
            model[f"hands_components{side}"] = np.linalg.qr(rng.standard_normal((45, 45)))[0]
            model[f"hands_mean{side}"] = 0.3 * rng.standard_normal(45)  # unused: flat hands
    with open(path, "wb") as f:
        pickle.dump(model, f, protocol=2)
    return model


def _naive_smpl(model, betas, body_pose, parents=SMPL_PARENTS_24):
    """Plain numpy SMPL (shape blend, joint regression, pose blend, kinematic chain, LBS), body frame; the joints
    after the 22 body joints (SMPL's hands, SMPL+H's fingers) stay at rest."""
    J = len(parents)
    v_shaped = model["v_template"] + model["shapedirs"] @ betas
    Jr = model["J_regressor"].toarray() @ v_shaped
    pose = np.concatenate([np.zeros(3), body_pose.reshape(-1), np.zeros(3 * (J - 22))]).reshape(J, 3)
    R = Rotation.from_rotvec(pose).as_matrix()
    v_posed = v_shaped + model["posedirs"] @ (R[1:] - np.eye(3)).reshape(-1)
    G = np.zeros((J, 4, 4))
    for j in range(J):
        local = np.eye(4)
        local[:3, :3] = R[j]
        local[:3, 3] = Jr[j] - (Jr[parents[j]] if j else 0)
        G[j] = local if j == 0 else G[parents[j]] @ local
    A = G.copy()
    for j in range(J):
        A[j, :3, 3] -= G[j, :3, :3] @ Jr[j]
    T = np.einsum("vj,jab->vab", model["weights"], A)
    verts = np.einsum("vab,vb->va", T[:, :3, :3], v_posed) + T[:, :3, 3]
    joints = G[:22, :3, 3]
    return verts - joints[0], joints - joints[0]


def test_smpl_model_file_matches_naive_reference(tmp_path):
    path = tmp_path / "SMPL_NEUTRAL.pkl"
    model = _write_tiny_smpl(path)
    body = build_body_model("smpl", model_path=path)
    body = body.double()
    rng = np.random.default_rng(3)
    betas, pose = rng.standard_normal(10), 0.4 * rng.standard_normal((21, 3))
    out = body(torch.as_tensor(betas)[None], torch.as_tensor(pose)[None])
    v_ref, j_ref = _naive_smpl(model, betas, pose)
    np.testing.assert_allclose(out.vertices[0].numpy(), v_ref, atol=1e-6)
    np.testing.assert_allclose(out.joints[0].numpy(), j_ref, atol=1e-6)
    assert body.faces.shape == (len(model["f"]), 3) and body.num_betas == 10
    assert set(body.parts) >= {"left_hand", "right_hand", "back", "butt"}


def test_smplh_model_file_matches_naive_reference(tmp_path):
    """BEHAVE's SMPL+H through smplx, on a 52-joint model file in the MANO v1.2 layout written here: flat hands,
    the 22 body joints posed, against the naive loop."""
    path = tmp_path / "SMPLH_MALE.pkl"
    model = _write_tiny_smpl(path, seed=1, parents=SMPLH_PARENTS_52, hands=True)
    body = build_body_model("smplh", model_path=path).double()
    rng = np.random.default_rng(4)
    betas, pose = rng.standard_normal(10), 0.4 * rng.standard_normal((21, 3))
    out = body(torch.as_tensor(betas)[None], torch.as_tensor(pose)[None])
    v_ref, j_ref = _naive_smpl(model, betas, pose, SMPLH_PARENTS_52)
    np.testing.assert_allclose(out.vertices[0].numpy(), v_ref, atol=1e-6)
    np.testing.assert_allclose(out.joints[0].numpy(), j_ref, atol=1e-6)
    assert set(body.parts) >= {"left_hand", "right_hand"}
    no_hands = tmp_path / "SMPLH_NOHANDS.pkl"
    _write_tiny_smpl(no_hands, parents=SMPLH_PARENTS_52)
    with pytest.raises(ValueError, match="SMPL\\+H.*hands_components"):
        build_body_model("smplh", model_path=no_hands)


def test_smpl_loader_refuses_code_and_reports_problems(tmp_path):
    class Evil:
        def __reduce__(self):
            import os

            return (os.system, ("echo pwned",))

    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"v_template": Evil()}))
    with pytest.raises(UnsafePickleError, match="os.system|posix.system"):
        build_body_model("smpl", model_path=evil)
    with pytest.raises(FileNotFoundError, match="SMPL"):
        build_body_model("smpl", model_path=tmp_path / "missing.pkl")
    partial = tmp_path / "partial.npz"
    np.savez(partial, v_template=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="missing"):
        build_body_model("smpl", model_path=partial)
    with pytest.raises(ValueError, match="model_path"):
        build_body_model("smplx")


def test_anny_joints_only_path_matches_the_skinned_path(anny_body):
    """``with_vertices=False`` builds the skeleton without the rest vertices: same joints, same gradients."""
    gen = torch.Generator().manual_seed(3)
    betas = (torch.randn(5, 6, generator=gen) * 0.8).requires_grad_()
    pose = (torch.randn(5, 21, 3, generator=gen) * 0.3).requires_grad_()
    orient, transl = torch.randn(5, 3, generator=gen) * 0.5, torch.randn(5, 3, generator=gen)
    full = anny_body(betas, pose, orient, transl)
    fast = anny_body(betas, pose, orient, transl, with_vertices=False)
    assert fast.vertices is None
    torch.testing.assert_close(fast.joints, full.joints, rtol=0, atol=1e-6)
    w = torch.randn(5, 22, 3, generator=gen)
    g_full = torch.autograd.grad((full.joints * w).sum(), (betas, pose))
    g_fast = torch.autograd.grad((fast.joints * w).sum(), (betas, pose))
    for a, b in zip(g_fast, g_full):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)


def test_warp_initialises_without_the_cuda_driver_warning_on_a_cpu_machine(tmp_path):
    """Plain ``warp.init()`` on a machine without a CUDA driver prints warp's driver warning on stderr; through
    :func:`hoi.body.anny_body.init_warp` (how the body model starts warp) nothing of it is left, and nothing on
    stdout either."""
    import subprocess
    import sys

    if torch.cuda.is_available():
        pytest.skip("a CUDA machine: warp finds its driver and has nothing to warn about")
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    plain = subprocess.run(
        [sys.executable, "-c", f"import warp; warp.config.kernel_cache_dir = {str(tmp_path)!r}; warp.init()"],
        capture_output=True,
        text=True,
        env=env,
    )
    if "CUDA driver" not in plain.stderr:
        pytest.skip("this machine's warp prints no driver warning to remove")
    code = (
        "from pathlib import Path; from hoi.body.anny_body import init_warp; "
        f"init_warp(Path({str(tmp_path)!r})); import warp; warp.init()"
    )
    ours = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert ours.returncode == 0, ours.stderr
    assert "CUDA" not in ours.stderr and ours.stdout == ""


def test_job_body_model_takes_the_kind_the_model_file_and_the_cache_from_the_job(monkeypatch):
    """A job's body: the kind of its params, its body_model input where it has one (a licensed file), else none,
    and the config's cache dir."""
    from types import SimpleNamespace

    import hoi.body

    calls = []
    monkeypatch.setattr(hoi.body, "build_body_model", lambda *a: calls.append(a) or "body")
    job = lambda inputs: SimpleNamespace(  # noqa: E731
        params=SimpleNamespace(body={"kind": "smpl"}), input=inputs, config={"body": {"cache_dir": "/c"}}
    )
    assert hoi.body.job_body_model(job(SimpleNamespace(body_model="/m/SMPL_NEUTRAL.pkl"))) == "body"
    hoi.body.job_body_model(job(SimpleNamespace()))
    assert calls == [("smpl", "/m/SMPL_NEUTRAL.pkl", "/c"), ("smpl", None, "/c")]


def test_anny_joints_of_videos_in_one_batch_are_bit_for_bit_one_video_at_a_time(anny_body, tmp_path):
    """joints_of_videos batches the videos' forward kinematics: the joints and their gradients (shape and pose)
    equal, bit for bit, the forward of each video alone, whatever the videos' lengths; the SMPL path (no exact
    batch) computes each video alone. Bad inputs are named."""
    gen = torch.Generator().manual_seed(7)
    for frames in ([1], [3, 1, 4, 2, 3], [3] * 20 + [5, 1, 12]):
        V, N = len(frames), sum(frames)
        betas = (torch.randn(V, 6, generator=gen) * 0.8).requires_grad_()
        pose = (torch.randn(N, 21, 3, generator=gen) * 0.4).requires_grad_()
        w = torch.randn(N, 22, 3, generator=gen)
        batched = anny_body.joints_of_videos(betas, pose, frames)
        g_batched = torch.autograd.grad((batched * w).sum(), (betas, pose))
        rows = torch.split(torch.arange(N), frames)
        alone = torch.cat(
            [
                anny_body(betas[v][None].expand(len(r), -1), pose[r], with_vertices=False).joints
                for v, r in enumerate(rows)
            ]
        )
        g_alone = torch.autograd.grad((alone * w).sum(), (betas, pose))
        assert anny_body.batches_videos_exactly
        assert torch.equal(batched, alone), (batched - alone).abs().max()
        for a, b in zip(g_batched, g_alone):
            assert torch.equal(a, b), (a - b).abs().max()
    with pytest.raises(ValueError, match="frame counts"):
        anny_body.joints_of_videos(betas, pose, [])
    with pytest.raises(ValueError, match="body_pose must have shape"):
        anny_body.joints_of_videos(betas, pose, [1] * V)
    with pytest.raises(ValueError, match="betas holds NaN"):
        anny_body.joints_of_videos(betas.detach() * np.nan, pose, frames)

    _write_tiny_smpl(tmp_path / "SMPL_NEUTRAL.pkl")
    smpl = build_body_model("smpl", model_path=tmp_path / "SMPL_NEUTRAL.pkl")
    b, p = torch.randn(2, smpl.num_betas, generator=gen), torch.randn(5, 21, 3, generator=gen) * 0.3
    assert not smpl.batches_videos_exactly
    expect = torch.cat([smpl(b[0][None].expand(2, -1), p[:2]).joints, smpl(b[1][None].expand(3, -1), p[2:]).joints])
    expect = expect.to(smpl.dtype)
    assert torch.equal(smpl.joints_of_videos(b, p, [2, 3]), expect)
