"""hoi.fit: each loss against a naive reference or a closed form, zero/minimal at the truth, finite gradients;
a fit started at the truth stays there; settings and input errors."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from hoi.fit import FitInputs, FitSettings, fit_frames, relative_object_pose
from hoi.fit import losses as L
from hoi.fit.synthetic import exact_observations as truth_scene
from hoi.geometry import axis_angle_to_matrix, project

DT = torch.float64


def rand_rot(n, seed=0, scale=1.0):
    g = torch.Generator().manual_seed(seed)
    return axis_angle_to_matrix(scale * torch.randn(n, 3, generator=g, dtype=DT))


K2 = torch.tensor([[300.0, 300.0, 128.0, 128.0], [250.0, 260.0, 120.0, 130.0]], dtype=DT)


# ------------------------------------------------------------------------------------------------ L_J
def test_joint_loss_matches_naive_and_is_zero_at_truth():
    g = torch.Generator().manual_seed(0)
    X = torch.randn(2, 22, 3, generator=g, dtype=DT) * 0.3 + torch.tensor([0, 0, 3.0], dtype=DT)
    uv = project(X, K2)
    conf = torch.rand(2, 22, generator=g, dtype=DT)
    assert torch.allclose(L.joint_loss(X, K2, uv, conf), torch.zeros(2, dtype=DT), atol=1e-18)
    kp = uv + torch.randn(2, 22, 2, generator=g, dtype=DT)
    got = L.joint_loss(X, K2, kp, conf)
    for b in range(2):
        num = sum(conf[b, j] * ((uv[b, j] - kp[b, j]) ** 2).sum() for j in range(22))
        assert torch.isclose(got[b], num / conf[b].sum())
    Xg = X.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: L.joint_loss(x, K2, kp, conf), (Xg,))


# ------------------------------------------------------------------------------------------------ L_coor
def corr_setup(seed=0, M=50):
    g = torch.Generator().manual_seed(seed)
    c = torch.randn(2, M, 3, generator=g, dtype=DT) * 0.2
    R = rand_rot(2, seed)
    t = torch.tensor([[0.1, -0.2, 3.0], [-0.3, 0.1, 2.5]], dtype=DT)
    px = project(c @ R.transpose(1, 2) + t[:, None], K2)
    return c, R, t, px


def test_correspondence_loss_zero_at_truth_and_naive_trim():
    c, R, t, px = corr_setup()
    w = torch.ones(2, 50, dtype=DT)
    pts = (c @ R.transpose(1, 2) + t[:, None])[:, None]
    assert L.correspondence_loss(pts, K2, px, w, trim=0.02).abs().max() < 1e-18
    # one gross outlier per frame: dropped by the 2% trim (floor(0.02 * 50) = 1 pixel), counted without it
    bad = px.clone()
    bad[:, 7] += 80.0
    noisy = bad + 0.5
    got = L.correspondence_loss(pts, K2, noisy, w, trim=0.02)
    uv = project(pts[:, 0], K2)
    for b in range(2):
        r2 = ((uv[b] - noisy[b]) ** 2).sum(-1)
        keep = torch.argsort(r2)[:-1]
        assert torch.isclose(got[b], r2[keep].mean())
    assert torch.allclose(L.correspondence_loss(pts, K2, noisy, w, trim=0.0), ((uv - noisy) ** 2).sum(-1).mean(-1))


def test_correspondence_loss_min_over_symmetric_alternatives_and_padding():
    c, R, t, px = corr_setup(1)
    S = axis_angle_to_matrix(torch.tensor([[0.0, math.pi, 0.0]], dtype=DT))[0]
    # the pose R S^-1 sees S c where R sees c: alternative 1 of that pose fits exactly
    Rt = R @ S.T
    alts = torch.stack([c, c @ S.T], 1)  # (B, 2, M, 3)
    pts = alts @ Rt[:, None].transpose(-1, -2) + t[:, None, None]
    w = torch.ones(2, 50, dtype=DT)
    w[:, 40:] = 0  # padding entries must not count, whatever their values
    px_pad = px.clone()
    px_pad[:, 40:] = 1e4
    assert L.correspondence_loss(pts, K2, px_pad, w, trim=0.0).abs().max() < 1e-16
    assert L.correspondence_loss(pts[:, :1], K2, px_pad, w, trim=0.0).min() > 1.0


# ------------------------------------------------------------------------------------------------ L_norm
def test_norm_loss_zero_at_estimate_closed_form_and_gradients():
    g = torch.Generator().manual_seed(0)
    pose, betas = torch.randn(3, 21, 3, generator=g, dtype=DT), torch.randn(3, 6, generator=g, dtype=DT)
    assert L.norm_loss(pose, pose, betas, betas).abs().max() == 0
    dp, db = torch.zeros_like(pose), torch.zeros_like(betas)
    dp[0, 4, 1], db[1, 2] = 0.5, -2.0  # one pose angle off by 0.5 rad, one shape coefficient by 2
    got = L.norm_loss(pose + dp, pose, betas + db, betas, 0.3, 0.2)
    torch.testing.assert_close(got, torch.tensor([0.3 * 0.25, 0.2 * 4.0, 0.0], dtype=DT))
    p = pose.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: L.norm_loss(x, pose, betas, betas, 0.3, 0.2), (p,))


# ------------------------------------------------------------------------------------------------ L_contact
def test_contact_loss_matches_the_papers_formula_and_the_normalised_form():
    g = torch.Generator().manual_seed(0)
    a, b = torch.randn(2, 7, 3, generator=g, dtype=DT), torch.randn(2, 5, 3, generator=g, dtype=DT)
    wa, wb = torch.rand(2, 7, generator=g, dtype=DT), torch.rand(2, 5, generator=g, dtype=DT)
    wa[0, 3] = 0  # padding
    wb[1, 0] = 0
    paper, normalised = L.contact_loss(a, wa, b, wb), L.contact_loss(a, wa, b, wb, form="normalised")
    for f in range(2):
        Ch = [i for i in range(7) if wa[f, i] > 0]
        Co = [j for j in range(5) if wb[f, j] > 0]
        dist = lambda i, j: math.sqrt(sum((float(a[f, i, k]) - float(b[f, j, k])) ** 2 for k in range(3)))  # noqa
        w = lambda i, j: float(wa[f, i]) * float(wb[f, j])  # noqa: E731 - w_ij = a_i b_j
        # the paper: (1/|C_h|) sum_i min_j w_ij d_ij + (1/|C_o|) sum_j min_i w_ij d_ij
        ref = sum(min(w(i, j) * dist(i, j) for j in Co) for i in Ch) / len(Ch) + sum(
            min(w(i, j) * dist(i, j) for i in Ch) for j in Co
        ) / len(Co)
        assert math.isclose(float(paper[f]), ref, rel_tol=1e-10)
        ref_n = sum(float(wa[f, i]) * min(dist(i, j) for j in Co) for i in Ch) / sum(float(wa[f, i]) for i in Ch) + sum(
            float(wb[f, j]) * min(dist(i, j) for i in Ch) for j in Co
        ) / sum(float(wb[f, j]) for j in Co)
        assert math.isclose(float(normalised[f]), ref_n, rel_tol=1e-10)
    for form in ("paper", "normalised"):
        assert L.contact_loss(a, wa, a, wa, form=form).abs().max() < 1e-12  # touching sets: zero
        empty = torch.zeros(2, 5, dtype=DT)
        assert (L.contact_loss(a, wa, b, empty, form=form) == 0).all()  # no candidates: no loss, no NaN
        x = a.clone().requires_grad_(True)
        L.contact_loss(x, wa, b, empty, form=form).sum().backward()
        assert torch.isfinite(x.grad).all()
        x = a.clone().requires_grad_(True)
        assert torch.autograd.gradcheck(lambda p: L.contact_loss(p, wa, b, wb, form=form), (x,))
    with pytest.raises(ValueError, match="form must be one of"):
        L.contact_loss(a, wa, b, wb, form="chamfer")


def test_contact_weights_computed_once_give_every_call_the_same_values_and_gradients():
    """The fit derives the candidates' weights once (L.ContactWeights) for all its steps: each call with them gives
    bit for bit the loss and the gradients of a call that derives them itself, in both forms, with padding."""
    g = torch.Generator().manual_seed(1)
    wa, wb = torch.rand(3, 40, generator=g, dtype=DT), torch.rand(3, 30, generator=g, dtype=DT)
    wa[0, 25:], wb[1, 10:], wb[2] = 0, 0, 0  # padding, and a frame without object candidates
    for form in ("paper", "normalised"):
        once = L.ContactWeights.of(wa, wb, form)
        for _ in range(3):  # new points every step, as the fit's
            a = torch.randn(3, 40, 3, generator=g, dtype=DT, requires_grad=True)
            b = torch.randn(3, 30, 3, generator=g, dtype=DT, requires_grad=True)
            fresh = L.contact_loss(a, wa, b, wb, form)
            fresh_grads = torch.autograd.grad(fresh.sum(), (a, b))
            reused = L.contact_loss(a, None, b, None, weights=once)
            assert torch.equal(fresh, reused) and float(reused[2].detach()) == 0.0
            for x, y in zip(fresh_grads, torch.autograd.grad(reused.sum(), (a, b))):
                assert torch.equal(x, y)


# ------------------------------------------------------------------------------------------------ L_prior
def test_prior_loss_equals_naive_negative_log_prob_in_both_reductions():
    from hoi.flow import FlowConfig, HOIFlow

    n_kp = 4
    flow = HOIFlow(FlowConfig(dim=3 * (n_kp + 1), depth=2, width=16, condition="none")).double().eval()
    g = torch.Generator().manual_seed(0)
    X = torch.randn(2, n_kp, 3, generator=g, dtype=DT)
    cams = torch.randn(2, 3, 3, generator=g, dtype=DT) * 3
    per_dim, full = L.prior_loss(flow, None, X, cams), L.prior_loss(flow, None, X, cams, reduction="full")
    D = 3 * (n_kp + 1)
    for b in range(2):
        # the item of view j: unit rays from the camera to each point, then the camera centre (paper eq. 6-7)
        nll = []
        for j in range(3):
            c = cams[b, j]
            rays = [(X[b, i] - c) / (X[b, i] - c).norm() for i in range(n_kp)]
            item = torch.cat(rays + [c]).reshape(1, -1)
            nll.append(-float(flow.log_prob(item)[0].detach()))
        assert math.isclose(float(full[b].detach()), sum(nll) / 3, rel_tol=1e-9)  # -log p averaged over the m views
        assert math.isclose(float(per_dim[b].detach()), sum(nll) / 3 / D, rel_tol=1e-9)  # the authors' code: / D
    Xg, cg = X.clone().requires_grad_(True), cams.clone().requires_grad_(True)
    L.prior_loss(flow, None, Xg, cg).sum().backward()
    assert torch.isfinite(Xg.grad).all() and torch.isfinite(cg.grad).all() and Xg.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="reduction must be one of"):
        L.prior_loss(flow, None, X, cams, reduction="sum")


# ------------------------------------------------------------------------------------------------ PHOSA terms
def test_coarse_and_fine_interaction_closed_forms():
    body = torch.zeros(1, 4, 3, dtype=DT)
    body[0, :, 0] = torch.tensor([-1.0, 1.0, -1.0, 1.0])
    body[0, :, 1] = torch.tensor([-1.0, -1.0, 1.0, 1.0])
    obj = body * 0.1 + torch.tensor([0.5, 0.0, 0.0], dtype=DT)  # inside the body's box: centroid distance 0.5
    assert torch.isclose(L.coarse_interaction_loss(body, obj), torch.tensor([0.5], dtype=DT))
    far = body * 0.1 + torch.tensor([5.0, 0.0, 0.0], dtype=DT)  # boxes apart: no coarse loss
    assert L.coarse_interaction_loss(body, far)[0] == 0
    pairs = [(torch.tensor([0, 2]), torch.tensor([0])), (torch.tensor([1]), torch.tensor([3]))]
    # pair 1: centroid (-1, 0, 0) vs obj[0] = (0.4, -0.1, 0): 1.4036 > threshold 1 -> off; pair 2:
    # |(1,-1,0)-(0.6,0.1,0)|
    d2 = float(np.linalg.norm([0.4, -1.1, 0.0]))
    assert torch.isclose(L.fine_interaction_loss(body, obj, pairs, 1.2), torch.tensor([d2], dtype=DT))
    d1 = float(np.linalg.norm([1.4, 0.1, 0.0]))
    assert torch.isclose(L.fine_interaction_loss(body, obj, pairs, 2.0), torch.tensor([d1 + d2], dtype=DT))


def test_splat_depth_matches_naive_loop():
    g = torch.Generator().manual_seed(0)
    P = torch.randn(2, 300, 3, generator=g, dtype=DT) * torch.tensor([0.6, 0.6, 0.3], dtype=DT) + torch.tensor(
        [0, 0, 3.0], dtype=DT
    )
    D = L.splat_depth(P, K2, 256, 256, stride=8)
    uv = project(P, K2)
    ref = np.full((2, 32, 32), np.inf)
    for b in range(2):
        for i in range(300):
            c, r = int(np.floor(float(uv[b, i, 0]) / 8)), int(np.floor(float(uv[b, i, 1]) / 8))
            if 0 <= c < 32 and 0 <= r < 32:
                ref[b, r, c] = min(ref[b, r, c], float(P[b, i, 2]))
    assert np.array_equal(D.numpy(), ref)
    Pg = P.clone().requires_grad_(True)
    d = L.splat_depth(Pg, K2, 256, 256, stride=8)
    d[torch.isfinite(d)].sum().backward()
    assert Pg.grad[..., 2].sum() == torch.isfinite(d).sum()  # one unit of gradient per covered cell


def test_ordinal_depth_penalises_the_wrong_order():
    person = torch.zeros(1, 2, 2, dtype=torch.bool)
    person[0, 0] = True  # top row: the person is in front
    obj = ~person
    near, far = torch.full((1, 2, 2), 2.0, dtype=DT), torch.full((1, 2, 2), 3.0, dtype=DT)
    body_d = torch.where(person, near, far)  # consistent with the masks
    obj_d = torch.where(person, far, near)
    good = L.ordinal_depth_loss(body_d, obj_d, person, obj)
    bad = L.ordinal_depth_loss(obj_d, body_d, person, obj)
    assert torch.isclose(good, torch.nn.functional.softplus(torch.tensor([-1.0], dtype=DT)))
    assert torch.isclose(bad, torch.nn.functional.softplus(torch.tensor([1.0], dtype=DT)))
    uncovered = torch.full((1, 2, 2), float("inf"), dtype=DT)
    assert L.ordinal_depth_loss(uncovered, obj_d, person, obj)[0] == 0


# ------------------------------------------------------------------------------------------------ settings
def test_settings_validation():
    with pytest.raises(ValueError, match="interaction"):
        FitSettings(interaction="magic")
    with pytest.raises(ValueError, match="prior_reduction"):
        FitSettings(prior_reduction="mean")
    with pytest.raises(ValueError, match="contact_form"):
        FitSettings(contact_form="chamfer")
    with pytest.raises(ValueError, match="lambda_prior"):
        FitSettings(lambda_prior=-1.0)
    with pytest.raises(ValueError, match="unknown fit settings keys"):
        FitSettings.from_dict({"lambda_priors": 0.1})
    s = FitSettings(lambda_prior=0.0, lambda_contact=0.0)
    assert not s.uses_prior and not s.uses_contact and not s.needs_vertices
    assert FitSettings(interaction="phosa", lambda_fine=1.0).needs_vertices


def test_relative_object_pose_round_trip():
    cam_R, R_c = rand_rot(3, 1), rand_rot(3, 2)
    g = torch.Generator().manual_seed(0)
    cam_T, t_c = torch.randn(3, 3, generator=g, dtype=DT), torch.randn(3, 3, generator=g, dtype=DT)
    R_rel, t_rel = relative_object_pose(cam_R, cam_T, R_c, t_c)
    X = torch.randn(3, 5, 3, generator=g, dtype=DT)
    via_body = (X @ R_rel.transpose(1, 2) + t_rel[:, None]) @ cam_R.transpose(1, 2) + cam_T[:, None]
    direct = X @ R_c.transpose(1, 2) + t_c[:, None]
    assert torch.allclose(via_body, direct, atol=1e-12)


# ------------------------------------------------------------------------------------------------ whole fit
def test_fit_started_at_truth_stays_there(anny_body):
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    s = FitSettings(steps_object=20, steps_all=20, lr=0.01, lambda_prior=0.0, lambda_contact=0.0, body_global="fixed")
    res = fit_frames(inp, anny_body, template, s)
    # Adam's first steps have the size of lr whatever the gradient: "stays" means within a pixel and a centimetre
    assert res.losses["coor"].max() < 0.1 * 1.0 and res.losses["J"].max() < 0.01 * 1.0
    assert np.abs(res.obj_t - truth["obj_t"]).max() < 0.02
    assert np.abs(res.cam_T - truth["cam_T"]).max() < 1e-6  # the global pose kept
    # with the global pose free, the body's depth from 2D joints alone is flat-ish (shape trades against distance):
    # it drifts by Adam's steps, under 1% of the distance, and the relative object pose carries that drift
    free = fit_frames(inp, anny_body, template, FitSettings(**{**s.__dict__, "body_global": "free"}))
    dist = np.linalg.norm(truth["cam_T"], axis=-1)
    drift = np.abs(free.cam_T - truth["cam_T"]).max(-1)
    assert (drift < 0.01 * dist).all(), (drift, dist)
    assert (np.abs(free.obj_t - truth["obj_t"]).max(-1) < drift + 0.02).all()
    assert free.losses["coor"].max() < 0.1 * 1.0 and free.losses["J"].max() < 0.01 * 1.0
    assert np.allclose(res.init["obj_t"], truth["obj_t"], atol=1e-5)
    assert np.abs(res.obj_scale - 1).max() < 0.02


def test_phosa_fit_keeps_the_image_fit(anny_body):
    """PHOSA's terms are not 0 at the truth (the coarse term pulls the centroids together): the object may slide
    along its viewing ray, but it keeps its image-plane fit, and every term stays finite."""
    from hoi.fit.stage import phosa_part_pairs
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    s = FitSettings(
        steps_object=15,
        steps_all=15,
        lr=0.01,
        interaction="phosa",
        lambda_prior=0.0,
        lambda_contact=0.0,
        lambda_coarse=0.1,
        lambda_fine=1.0,
        lambda_depth=0.5,
    )
    res = fit_frames(inp, anny_body, template, s, phosa_pairs=phosa_part_pairs("barbell", anny_body, template))
    assert {"coarse", "fine", "depth"} <= set(res.losses)
    assert all(np.isfinite(v).all() for v in res.losses.values())
    assert res.losses["coor"].max() < 0.1 * 5.0 and res.losses["J"].max() < 0.01 * 5.0


def test_the_fixed_bodys_depth_is_splatted_once_in_phase_two_with_the_same_fit(anny_body, monkeypatch):
    """In phase 2 the body and its camera are not optimised: the body's splatted depth (PHOSA's ordinal term) is
    computed once and reused. The reference: the same fit splatting it from the graph at every step, as before;
    every result, history included, is bit for bit the same, and phase 2 splatted the body once."""
    from hoi.fit import optimize
    from hoi.fit.stage import phosa_part_pairs
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, _ = truth_scene(anny_body, template)
    inp.init_obj_t = inp.init_obj_t * 1.1
    s = FitSettings(
        steps_object=2, steps_relative=6, steps_all=3, lr=0.01, interaction="phosa", lambda_prior=0.0,
        lambda_contact=0.0, lambda_coarse=0.1, lambda_fine=1.0, lambda_depth=0.5,
    )  # fmt: skip
    pairs = phosa_part_pairs("barbell", anny_body, template)
    splats = []
    real_splat = L.splat_depth
    monkeypatch.setattr(L, "splat_depth", lambda *a, **k: splats.append(1) or real_splat(*a, **k))
    cached = fit_frames(inp, anny_body, template, s, phosa_pairs=pairs)
    # phase 2: the body once, the object each step; phase 3 and the final losses: both each time
    assert len(splats) == (1 + 6) + 2 * 3 + 2

    def every_step(self, vertices, st, phase):
        cam = vertices @ st["cam_R"].transpose(1, 2) + st["cam_T"][:, None]
        return L.splat_depth(cam, self.K, self.inp.width, self.inp.height, self.cfg.depth_stride)

    monkeypatch.setattr(optimize.Objective, "_body_depth", every_step)
    reference = fit_frames(inp, anny_body, template, s, phosa_pairs=pairs)
    for name in ("obj_R", "obj_t", "obj_scale", "betas", "body_pose", "cam_R", "cam_T"):
        np.testing.assert_array_equal(getattr(cached, name), getattr(reference, name), err_msg=name)
    assert cached.history == reference.history and len(splats) == 15 + 2 * 6 + 2 * 3 + 2


def test_fit_recovers_scale_depth_and_contact_candidates(anny_body):
    """A wrong object depth at the start: phase 1 keeps the image-plane fit and brings s back to ~1."""
    from hoi.objects import load_template
    from hoi.occlusion.mean import MeanOcclusion

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    inp.init_obj_t = inp.init_obj_t * np.array([[1.0], [1.0]]) * 1.3  # 30% too far along the viewing ray
    mean = MeanOcclusion(body=np.ones(anny_body.num_vertices), object=np.ones(template.num_vertices), n_frames=1)
    s = FitSettings(steps_object=150, steps_all=0, lambda_prior=0.0, lambda_contact=0.0)
    res = fit_frames(inp, anny_body, template, s)
    err = np.linalg.norm(res.obj_t - truth["obj_t"], axis=-1)
    init_err = np.linalg.norm(res.init["obj_t"] - truth["obj_t"], axis=-1)
    assert (err < 0.1 * init_err).all(), (err, init_err)
    assert np.abs(res.obj_scale - 1).max() < 1e-3
    # phase 2 with the contact loss: candidates from the occlusion map (everything allowed by the mean map)
    s = FitSettings(steps_object=150, steps_all=3, lambda_prior=0.0, lambda_contact=1.0, eta=0.5)
    res = fit_frames(inp, anny_body, template, s, mean_map=mean)
    assert (res.contact_candidates > 0).any() and np.isfinite(res.losses["contact"]).all()


def test_the_relative_phase_moves_the_object_and_cameras_and_leaves_the_body(anny_body):
    """Phase 2 (the authors' first phase): the object's pose and scale and the virtual cameras change, the body's
    parameters stay bit for bit; phase 3 then moves the body too."""
    from hoi.flow import FlowConfig, HOIFlow
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, _ = truth_scene(anny_body, template)
    inp.init_obj_t = inp.init_obj_t * 1.2
    flow = HOIFlow(FlowConfig(dim=3 * (22 + len(template.keypoints) + 1), depth=2, width=16, condition="none"))
    s = FitSettings(steps_object=0, steps_relative=8, steps_all=0, lambda_contact=0.0, lambda_prior=1.0)
    res = fit_frames(inp, anny_body, template, s, flow=flow.to(anny_body.dtype))
    as_run = lambda a: np.asarray(a, np.float32).astype(np.float64)  # noqa: E731 - the body model's float32
    for name in ("betas", "body_pose", "cam_R", "cam_T"):
        np.testing.assert_array_equal(getattr(res, name), as_run(res.init[name]), err_msg=name)
    assert np.abs(res.obj_t - res.init["obj_t"]).max() > 1e-4
    assert [r["phase"] for r in res.history] == [2] * len(res.history) and "prior" in res.losses
    res3 = fit_frames(
        inp,
        anny_body,
        template,
        FitSettings(steps_object=0, steps_relative=0, steps_all=8, lambda_contact=0.0, lambda_prior=1.0),
        flow=flow.to(anny_body.dtype),
    )
    assert np.abs(res3.body_pose - res3.init["body_pose"]).max() > 1e-5


def test_the_oracle_layout_target_pulls_a_wrong_depth_to_the_truth(anny_body):
    """The prior diagnosis's upper bound: with the true layout as the target, an object started 30% too far along
    its viewing ray ends near the true relative pose; without the target, and without the (s - 1)^2 pull that
    would find the truth here (its s is 1), the image terms leave it where it started."""
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    with torch.no_grad():
        joints = (
            anny_body(
                torch.as_tensor(truth["betas"], dtype=anny_body.dtype),
                torch.as_tensor(truth["body_pose"], dtype=anny_body.dtype),
            )
            .joints.double()
            .numpy()
        )
    kp = np.asarray(template.keypoints) @ np.swapaxes(truth["obj_R"], 1, 2) + truth["obj_t"][:, None]
    inp.target_layout = np.concatenate([joints, kp], 1)
    inp.init_obj_t = inp.init_obj_t * 1.3
    base = dict(
        steps_object=60, steps_relative=120, steps_all=20, lambda_prior=0.0, lambda_contact=0.0, lambda_scale=0.0
    )
    oracle = fit_frames(inp, anny_body, template, FitSettings(**base, interaction="oracle", lambda_layout=100.0))
    alone = fit_frames(inp, anny_body, template, FitSettings(**base))
    err = lambda r: np.linalg.norm(r.obj_t - truth["obj_t"], axis=-1)  # noqa: E731
    assert (err(oracle) < 0.04).all() and "layout" in oracle.losses, err(oracle)
    assert (err(oracle) < 0.2 * err(alone)).all(), (err(oracle), err(alone))
    inp.target_layout = None
    with pytest.raises(ValueError, match="needs the true layouts"):
        fit_frames(inp, anny_body, template, FitSettings(**base, interaction="oracle", lambda_layout=1.0))


def test_top_candidates_keep_the_largest_weights():
    from hoi.fit.optimize import top_candidates

    idx, w = np.array([3, 5, 8, 9, 12]), np.array([0.2, 0.9, 0.2, 0.5, 0.1])
    i, ww = top_candidates(idx, w, 3)
    assert i.tolist() == [3, 5, 9] and ww.tolist() == [0.2, 0.9, 0.5]  # 0.2 tie: the lower index
    assert top_candidates(idx, w, 9)[0] is idx


def test_fit_needs_flow_and_mean_map(anny_body):
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, _ = truth_scene(anny_body, template, B=1)
    with pytest.raises(ValueError, match="no flow"):
        fit_frames(inp, anny_body, template, FitSettings(lambda_contact=0.0))
    with pytest.raises(ValueError, match="mean occlusion"):
        fit_frames(inp, anny_body, template, FitSettings(lambda_prior=0.0))


def test_fit_inputs_reject_bad_arrays(anny_body):
    from hoi.objects import load_template

    inp, _ = truth_scene(anny_body, load_template("barbell"), B=1)
    kw = {k: getattr(inp, k) for k in inp.__dataclass_fields__}
    with pytest.raises(ValueError, match="init_obj_t"):
        FitInputs(**{**kw, "init_obj_t": np.full((1, 3), np.nan)})
    with pytest.raises(ValueError, match="keypoints must have shape"):
        FitInputs(**{**kw, "keypoints": np.zeros((1, 21, 2))})
    with pytest.raises(ValueError, match="in front of the camera"):
        FitInputs(**{**kw, "init_cam_T": np.array([[0.0, 0.0, -1.0]])})


def test_fit_settings_defaults_agree_with_the_config_schema():
    """One value per default: the dataclass and the schema must not disagree (nor the embedded config)."""
    from dataclasses import fields
    from pathlib import Path

    import yaml

    root = Path(__file__).resolve().parents[1]
    props = yaml.safe_load((root / "workflow/schemas/config.schema.yaml").read_text())["$defs"]["fit_settings"][
        "properties"
    ]
    config = yaml.safe_load((root / "config/config.yaml").read_text())["fit"]["defaults"]
    checked = 0
    for f in fields(FitSettings):
        if f.name in props and "default" in props[f.name]:
            assert props[f.name]["default"] == f.default, f.name
            checked += 1
        if f.name in config:
            assert config[f.name] == f.default, f"config/config.yaml fit.defaults.{f.name}"
    assert checked >= 20


# ------------------------------------------------------------------------------------------------ references
def test_true_layout_density_matches_the_formula_written_out():
    """log p(x | b) = sum_k log N(d_k; normalize(X_bk - t_cam), sigma^2 I), flat in t_cam, as a naive loop."""
    from hoi.fit.reference_density import TrueLayoutDensity

    rng = np.random.default_rng(0)
    B, n, m, sigma = 3, 5, 4, 0.05
    layouts = rng.normal(size=(B, n, 3))
    cams = rng.normal(size=(B, m, 3)) * 3
    rays = rng.normal(size=(B, m, n, 3))
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    x = np.concatenate([rays, cams[:, :, None]], 2).reshape(B * m, -1)
    dens = TrueLayoutDensity(layouts, sigma, camera_distance=3.0)
    got = dens.log_prob(torch.as_tensor(x)).numpy()
    want = np.zeros(B * m)
    for b in range(B):
        for v in range(m):
            for k in range(n):
                mu = layouts[b, k] - cams[b, v]
                mu = mu / math.sqrt(sum(c * c for c in mu))
                for j in range(3):
                    r = rays[b, v, k, j] - mu[j]
                    want[b * m + v] += -0.5 * r * r / sigma**2 - math.log(sigma) - 0.5 * math.log(2 * math.pi)
    np.testing.assert_allclose(got, want, rtol=1e-10)
    np.testing.assert_allclose(dens.log_prob(torch.as_tensor(x).reshape(B, m, -1)).numpy(), want.reshape(B, m))
    # the maximum is at the true rays, whatever the camera
    true = np.concatenate([(layouts[:, None] - cams[:, :, None]), cams[:, :, None]], 2)
    true[:, :, :n] /= np.linalg.norm(true[:, :, :n], axis=-1, keepdims=True)
    top = dens.log_prob(torch.as_tensor(true.reshape(B * m, -1))).numpy()
    assert (top > got).all() and np.allclose(top, top[0])
    s = dens.sample(6)
    assert s.shape == (1, 6, 3 * (n + 1)) and np.allclose(s[0, :, -3:].norm(dim=-1).numpy(), 3.0)
    with pytest.raises(ValueError, match="layouts must be"):
        TrueLayoutDensity(layouts[0], sigma, 3.0)
    with pytest.raises(ValueError, match="sigma"):
        TrueLayoutDensity(layouts, 0.0, 3.0)
    with pytest.raises(ValueError, match="x must be"):
        dens.log_prob(torch.zeros(B * m, 7))


def test_the_perfect_density_through_the_prior_path_pulls_a_wrong_depth_to_the_truth(anny_body):
    """The perfect density (a Gaussian at the true layout) through the fit's own L_prior path, cameras drawn from it
    and optimised: an object started 30% too far along its viewing ray ends near the true relative pose."""
    from hoi.fit.reference_density import TrueLayoutDensity
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    with torch.no_grad():
        joints = anny_body(
            torch.as_tensor(truth["betas"], dtype=anny_body.dtype),
            torch.as_tensor(truth["body_pose"], dtype=anny_body.dtype),
        ).joints.double()
    kp = np.asarray(template.keypoints) @ np.swapaxes(truth["obj_R"], 1, 2) + truth["obj_t"][:, None]
    dens = TrueLayoutDensity(np.concatenate([joints.numpy(), kp], 1), 0.04, camera_distance=4.0)
    inp.init_obj_t = inp.init_obj_t * 1.3
    base = dict(steps_object=60, steps_relative=120, steps_all=0, lambda_contact=0.0, lambda_scale=0.0)
    fit = fit_frames(inp, anny_body, template, FitSettings(**base, lambda_prior=0.1), flow=dens)
    alone = fit_frames(inp, anny_body, template, FitSettings(**base, lambda_prior=0.0))
    err = lambda r: np.linalg.norm(r.obj_t - truth["obj_t"], axis=-1)  # noqa: E731
    assert (err(fit) < 0.05).all(), err(fit)
    assert (err(fit) < 0.25 * err(alone)).all(), (err(fit), err(alone))


def test_phase_three_keeps_the_body_global_pose_unless_freed(anny_body):
    """body_global fixed (the authors' code): phase 3 moves the body's pose, never its camera rotation and
    translation; free (the default): a body started too far moves."""
    from hoi.objects import load_template

    template = load_template("barbell")
    inp, truth = truth_scene(anny_body, template)
    inp.init_cam_T = inp.init_cam_T * 1.1
    inp.init_body_pose = inp.init_body_pose + 0.05
    base = dict(steps_object=0, steps_relative=0, steps_all=15, lr=0.01, lambda_prior=0.0, lambda_contact=0.0)
    fixed = fit_frames(inp, anny_body, template, FitSettings(**base, body_global="fixed"))
    as_run = lambda a: np.asarray(a, np.float32).astype(np.float64)  # noqa: E731 - the body model's float32
    for name in ("cam_R", "cam_T"):
        np.testing.assert_array_equal(fixed.__dict__[name], as_run(fixed.init[name]), err_msg=name)
    assert np.abs(fixed.body_pose - fixed.init["body_pose"]).max() > 1e-4
    free = fit_frames(inp, anny_body, template, FitSettings(**base, body_global="free"))
    assert np.abs(free.cam_T - free.init["cam_T"]).max() > 1e-3
    with pytest.raises(ValueError, match="body_global"):
        FitSettings(body_global="loose")


def test_true_intrinsics_keep_the_body_origins_pixel_and_scale_its_depth(anny_body):
    """The oracle-annotations flow's fits use the true K: the body's start keeps the pixel its origin projects to,
    and its depth scales with the focal length (an estimator's depth is in units of its assumed focal)."""
    from hoi.fit.stage import use_true_intrinsics
    from hoi.objects import load_template

    inp, _ = truth_scene(anny_body, load_template("barbell"))
    K0, T0 = inp.K.copy(), inp.init_cam_T.copy()
    K = K0 * np.array([1.3, 1.3, 1.0, 1.0]) + np.array([0.0, 0.0, 4.0, -3.0])
    use_true_intrinsics(inp, K)
    pix = lambda T, k: T[:, :2] / T[:, 2:] * k[:, :2] + k[:, 2:]  # noqa: E731 - where the origin projects
    np.testing.assert_allclose(pix(inp.init_cam_T, K), pix(T0, K0), atol=1e-9)
    np.testing.assert_allclose(inp.init_cam_T[:, 2], T0[:, 2] * 1.3, rtol=1e-12)
    assert np.array_equal(inp.K, K)
    with pytest.raises(ValueError, match="K must be"):
        use_true_intrinsics(inp, K[:1])


# ------------------------------------------------------------------------------------------------ settings rules
def test_the_settings_rules_are_torch_free_and_read_records_as_settings():
    """hoi.settings.fit imports without torch (the workflow parses it); uses_prior / uses_contact give the same answer
    on a FitSettings and on a metric record's settings dict; rung_label names each change against the defaults."""
    import subprocess
    import sys

    from hoi.settings.fit import FitSettings, rung_label, uses_contact, uses_prior

    code = "import sys, hoi.settings.fit, hoi.fit; assert 'torch' not in sys.modules, 'torch imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
    for interaction in ("wildhoi", "phosa", "oracle"):
        for lp, lc in ((0.0, 0.0), (0.1, 0.0), (0.0, 1.0), (0.1, 1.0)):
            fs = FitSettings(interaction=interaction, lambda_prior=lp, lambda_contact=lc)
            record = {"interaction": interaction, "lambda_prior": lp, "lambda_contact": lc, "virtual_cameras": 16}
            assert fs.uses_prior == uses_prior(record) == (interaction == "wildhoi" and lp > 0)
            assert fs.uses_contact == uses_contact(record) == (interaction == "wildhoi" and lc > 0)
    base = {"interaction": "wildhoi", "lambda_prior": 0.1, "lambda_contact": 1.0, "flow": None}
    assert rung_label(base, base, None) == "ours (default)"
    assert rung_label(base, {**base, "interaction": "oracle"}, None) == "true 3D layout as a fixed target (upper bound)"
    stronger = {**base, "lambda_prior": 1.0, "lambda_contact": 0.0}
    assert rung_label(base, stronger, None) == "lambda_prior x10, no contact"
    assert rung_label(base, {**base, "lambda_prior": 0.0}, None) == "no prior"
    noisy = {**base, "flow": "noise-001"}
    assert rung_label(base, noisy, {"noise": 0.01}) == "flow noise-001 (noise 0.01)"


def test_fit_needs_and_table_settings_of_every_configured_method():
    """What each configured method's fit job reads (hoi.settings.fit.fit_needs), against the rules written out here
    from the paper's terms: the prior reads a flow and the crops, the contact term the mean occlusion maps, and only
    the oracles read the test truth; table_settings keeps exactly the record's selector keys."""
    from hoi.config import deep_merge, load_config_file
    from hoi.settings.fit import SETTING_KEYS, fit_needs, table_settings
    from hoi.settings.flow import variant_settings

    root = Path(__file__).resolve().parents[1]
    config = load_config_file(root / "config/config.yaml", root / "workflow/schemas/config.schema.yaml")
    seen = set()
    for method, entry in config["fit"]["methods"].items():
        s = deep_merge(config["fit"]["defaults"], entry)
        flow = variant_settings(config, "cello", s.get("flow"))
        needs = fit_needs(s, flow)
        paper = s["interaction"] == "wildhoi"
        prior, contact = paper and s["lambda_prior"] > 0, paper and s["lambda_contact"] > 0
        oracle_flow = flow["condition"] == "archetype" or flow.get("annotations") == "oracle"
        want_truth = s["interaction"] == "oracle" or (prior and oracle_flow)
        assert needs == {"flow": prior, "frames": prior, "mean": contact, "truth": want_truth}, method
        seen.add((prior, contact, want_truth))
        rec = table_settings(s, flow["supervision"])
        assert list(rec) == list(SETTING_KEYS) and rec["flow_supervision"] == flow["supervision"]
        assert table_settings(s, flow["supervision"], 8) == {**rec, "train_videos": 8}
    assert {(False, False, False), (True, True, False), (True, True, True), (False, False, True)} <= seen
