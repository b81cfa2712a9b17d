"""hoi.flow: invertibility, log-determinants, density, training toward a known entropy, save/load, resume, crops,
the neighbour weight, and bad inputs. Small models throughout (the whole file runs in well under 90 s on 2 cores).
"""

import math

import numpy as np
import pytest
import torch
from scipy.optimize import brentq

from hoi.flow import (
    AugmentConfig,
    FlowConfig,
    FlowData,
    HOIFlow,
    TrainConfig,
    augment_crops,
    crops_to_tensor,
    flow_metadata,
    item_dim,
    load_flow,
    neighbour_weight,
    save_flow,
    square_box,
    square_crop,
    train_flow,
)
from hoi.flow.train import _batch_nll, _Tensors, _weighted
from hoi.geometry import points_to_25d


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    # Tiny matrices: one thread is much faster than two on a shared 2-core machine (OpenMP contention).
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


#: the unit tests' training baseline: no step cap, decay, noise, validation noise, neighbour subsampling or
#: patience unless a test asks for them (the pipeline's defaults, TrainConfig's own, are the config schema's)
UNIT_TRAIN = dict(
    batch_size=32,
    epochs=30,
    max_steps=None,
    weight_decay=0.0,
    noise=1e-3,
    val_noise=None,
    neighbours_per_anchor=None,
    log_every=100,
    checkpoint_every=500,
    patience=None,
)


def TC(**kw) -> TrainConfig:  # noqa: N802 - reads as the class it builds
    return TrainConfig(**{**UNIT_TRAIN, **kw})


def small_config(dim=12, **kw):
    base = dict(dim=dim, depth=3, width=24, cond_dim=8, image_size=16, cnn_width=4, keypoint_width=16, cond_dropout=0.0)
    base.update(kw)
    return FlowConfig(**base)


def perturbed(model, scale=0.1, seed=0):
    """Random non-trivial parameters (the couplings start as the identity)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(scale * torch.randn(p.shape, generator=g, dtype=p.dtype))
    return model


def condition_for(kind, b, dim, dtype=torch.float64, seed=1):
    g = torch.Generator().manual_seed(seed)
    if kind == "image":
        return torch.randint(0, 256, (b, 16, 16, 3), generator=g, dtype=torch.uint8)
    if kind == "keypoints":
        return torch.randn(b, dim, generator=g, dtype=dtype)
    return None


def synthetic_items(n, n_kp=3, seed=0):
    """2.5D items (N, n_kp + 1, 3) of a jittered rigid keypoint set seen from random camera centres."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(n_kp, 3)) * 0.3
    pts = base[None] + 0.02 * rng.normal(size=(n, n_kp, 3))
    az = rng.uniform(-math.pi, math.pi, n)
    t = np.stack([3 * np.sin(az), 0.3 * rng.normal(size=n), 3 * np.cos(az)], 1)
    return points_to_25d(torch.as_tensor(pts), torch.as_tensor(t)).numpy().astype(np.float32)


def no_neighbours(n):
    return dict(neighbours=np.zeros((n, 0), np.int64), distances=np.zeros((n, 0), np.float32))


# ------------------------------------------------------------------------------------------------ invertibility
@pytest.mark.parametrize("coupling", ["affine", "additive"])
@pytest.mark.parametrize("condition", ["image", "keypoints", "none"])
def test_round_trip_float64(coupling, condition):
    model = perturbed(HOIFlow(small_config(condition=condition, coupling=coupling, conditional_actnorm=True)).double())
    torch.set_grad_enabled(False)
    try:
        _round_trip(model, condition)
    finally:
        torch.set_grad_enabled(True)


def _round_trip(model, condition):
    x = torch.randn(5, 4, 3, dtype=torch.float64)  # (B, n + 1, 3)
    cond = condition_for(condition, 5, 12)
    z, logdet = model(x, cond)
    assert z.shape == (5, 12) and logdet.shape == (5,)
    assert (z - x.reshape(5, 12)).abs().max() > 1e-2  # the flow is not the identity
    back, back_logdet = model.inverse(z, cond)
    np.testing.assert_allclose(back.numpy(), x.reshape(5, 12).numpy(), atol=1e-5, rtol=0)
    np.testing.assert_allclose(back_logdet.numpy(), -logdet.detach().numpy(), atol=1e-6)  # the inverse's Jacobian
    # several items per condition: (B, m, D)
    xm = torch.randn(5, 3, 12, dtype=torch.float64)
    zm, ldm = model(xm, cond)
    assert zm.shape == (5, 3, 12) and ldm.shape == (5, 3)
    back_m, ld_back = model.inverse(zm, cond)
    np.testing.assert_allclose(back_m.numpy(), xm.numpy(), atol=1e-5, rtol=0)
    assert ld_back.shape == (5, 3)
    assert model.log_prob(xm, cond).shape == (5, 3)


@pytest.mark.parametrize("coupling", ["affine", "additive"])
def test_logdet_equals_autograd_jacobian(coupling):
    model = perturbed(
        HOIFlow(small_config(dim=6, condition="keypoints", coupling=coupling, conditional_actnorm=True)).double(),
        scale=0.3,
    )
    cond = condition_for("keypoints", 4, 6)
    feats = model.encode(cond).detach()
    x = torch.randn(4, 6, dtype=torch.float64)
    _, logdet = model(x, features=feats)
    for i in range(4):
        jac = torch.autograd.functional.jacobian(lambda v: model(v[None], features=feats[i : i + 1])[0][0], x[i])
        sign, ref = torch.linalg.slogdet(jac)
        assert sign != 0
        assert abs(float(ref) - float(logdet[i].detach())) < 1e-8, float(ref)
    assert (
        float((logdet - logdet.mean()).abs().max().detach()) > 1e-3
    )  # x-dependent for affine, cond-dependent actnorm both
    # the inverse map returns its own log-determinant, log|det dx/dz| (as nflows and normflows do)
    z = torch.randn(4, 6, dtype=torch.float64)
    h = model._rows((4,), None, feats)
    _, inv_logdet = model.flow.inverse(z, h)
    for i in range(4):
        jac = torch.autograd.functional.jacobian(lambda v: model.flow.inverse(v[None], h[i : i + 1])[0][0], z[i])
        sign, ref = torch.linalg.slogdet(jac)
        assert sign != 0 and abs(float(ref) - float(inv_logdet[i].detach())) < 1e-8, (float(ref), float(inv_logdet[i]))


def test_log_prob_differentiable_in_x_and_item_dim():
    # the fitting stage differentiates log p(X_2.5D(virtual cameras) | I) with respect to the items
    model = perturbed(HOIFlow(small_config(dim=6, condition="keypoints", depth=2, width=8)).double(), scale=0.3)
    model.requires_grad_(False)
    feats = model.encode(condition_for("keypoints", 2, 6))
    x = torch.randn(2, 3, 2, 3, dtype=torch.float64, requires_grad=True)  # (B, m, n + 1, 3)
    assert torch.autograd.gradcheck(lambda v: model.log_prob(v, features=feats), (x,))
    assert item_dim(4) == 81 and item_dim(14) == 111


# ------------------------------------------------------------------------------------------------ density
def test_density_integrates_to_one_and_matches_samples():
    model = perturbed(HOIFlow(small_config(dim=2, condition="none", depth=3, width=16)).double(), scale=0.25)
    model.eval()
    lim, n = 9.0, 601
    g = torch.linspace(-lim, lim, n, dtype=torch.float64)
    gx, gy = torch.meshgrid(g, g, indexing="ij")
    grid = torch.stack([gx.reshape(-1), gy.reshape(-1)], 1)
    with torch.no_grad():
        p = model.log_prob(grid).exp().reshape(n, n)
    cell = (g[1] - g[0]) ** 2
    x, logp = model.sample(40000, generator=torch.Generator().manual_seed(0), return_log_prob=True)
    x, logp = x[0], logp[0]
    inside = ((x.abs() < lim).all(1)).double().mean()
    assert inside > 0.9  # most of the mass on the grid
    assert abs(float(p.sum() * cell) - float(inside)) < 0.01, (float(p.sum() * cell), float(inside))
    # the probability of a box: density integral vs the fraction of samples (change of variables on both paths)
    box = (gx > 0) & (gy > -1)
    frac = ((x[:, 0] > 0) & (x[:, 1] > -1) & (x.abs() < lim).all(1)).double().mean()
    assert abs(float(p[box].sum() * cell) - float(frac)) < 0.015
    # the density returned by sample (inverse path) equals log_prob (forward path)
    with torch.no_grad():
        np.testing.assert_allclose(logp.detach().numpy(), model.log_prob(x).numpy(), atol=1e-8)


@pytest.mark.slow
def test_training_reduces_nll_toward_true_entropy():
    # banana: x = (y1, y2 + a y1^2), y ~ N(0, diag(s1^2, s2^2)); volume preserving, so H(x) = H(y) in closed form.
    rng = np.random.default_rng(0)
    s1, s2, a = 1.0, 0.2, 0.6

    def draw(n):
        y = rng.standard_normal((n, 2)) * [s1, s2]
        return np.stack([y[:, 0], y[:, 1] + a * y[:, 0] ** 2], 1).astype(np.float32)

    h_per_dim = math.log(2 * math.pi * math.e * s1 * s2) / 2
    train = FlowData(draw(4096), **no_neighbours(4096))
    val = FlowData(draw(4096))
    res = train_flow(
        train,
        val,
        FlowConfig(dim=2, condition="none", depth=4, width=32),
        TC(batch_size=256, epochs=30, lr=3e-3, noise=0.0, log_every=16, checkpoint_every=10**6),
        num_threads=1,
        device="cpu",
    )
    vals = [h["val_nll"] for h in res.history]
    assert vals[0] > h_per_dim + 0.2  # a Gaussian-like start is far off
    assert min(vals[-5:]) < h_per_dim + 0.04, (vals[-5:], h_per_dim)
    assert min(vals) > h_per_dim - 0.03  # cannot beat the entropy beyond sampling error
    assert res.device == "cpu" and res.steps == 30 * 16


@pytest.mark.slow
def test_image_condition_is_learned():
    # x on a circle of radius 3 at angle 2 theta (+ noise); the crop shows a bar at angle theta. An unconditional
    # model cannot beat the marginal entropy; the image-conditioned one must, and shuffled crops must hurt.
    import cv2

    def make(n, seed):
        rng = np.random.default_rng(seed)
        th = rng.uniform(0, np.pi, n)
        x = np.stack([3 * np.cos(2 * th), 3 * np.sin(2 * th), 0 * th], 1) + 0.05 * rng.standard_normal((n, 3))
        crops = rng.integers(0, 60, (n, 16, 16, 3)).astype(np.uint8)
        for i in range(n):
            dx, dy = 6 * np.cos(th[i]), 6 * np.sin(th[i])
            cv2.line(crops[i], (round(8 + dx), round(8 + dy)), (round(8 - dx), round(8 - dy)), (255, 200, 100), 2)
        return x.astype(np.float32), crops

    x, crops = make(1024, 0)
    xv, cv = make(256, 1)
    res = train_flow(
        FlowData(x, crops, **no_neighbours(1024)),
        FlowData(xv, cv),
        FlowConfig(dim=3, depth=3, width=32, cond_dim=16, image_size=16, cnn_width=8, cond_dropout=0.0),
        TC(batch_size=64, epochs=5, lr=2e-3, noise=0.0, log_every=16, augment=AugmentConfig(rotation=0)),
        num_threads=1,
    )
    marginal = (math.log(2 * math.pi * 3) + math.log(2 * math.pi * math.e * 0.05**2)) / 3  # per dimension
    own = res.history[-1]["val_nll"]
    assert own < marginal - 0.15, (own, marginal)
    with torch.no_grad():
        shuffled = float(-res.model.log_prob(xv, cv[np.random.default_rng(3).permutation(256)]).mean()) / 3
    assert shuffled > own + 1.0


# ------------------------------------------------------------------------------------------------ save / load
def test_save_load_same_log_prob(tmp_path):
    items = synthetic_items(64)
    nb = np.stack([(np.arange(64) + 1) % 64, (np.arange(64) + 2) % 64], 1)
    data = FlowData(items, neighbours=nb, distances=np.full((64, 2), 0.03, np.float32))
    res = train_flow(
        data,
        None,
        small_config(condition="keypoints", coupling="additive"),
        TC(batch_size=16, epochs=2, log_every=4),
        num_threads=1,
    )
    model = res.model
    assert all(bool(m.initialized) for m in model.modules() if hasattr(m, "initialized"))
    x = torch.as_tensor(items[:10]) + 0.001
    cond = torch.as_tensor(items[:10])
    with torch.no_grad():
        ref = model.log_prob(x, cond)
    path = tmp_path / "flow.pt"
    save_flow(model, path, metadata={"category": "cello", "steps": res.steps})
    torch.load(path, weights_only=True)  # no pickled objects
    loaded = load_flow(path)
    with torch.no_grad():
        assert torch.equal(loaded.log_prob(x, cond), ref)
        # the actnorm initialisation travelled with the weights: a training-mode pass does not redo it
        loaded.train()
        loaded.log_prob(x * 3 + 1, cond)
        loaded.eval()
        assert torch.equal(loaded.log_prob(x, cond), ref)
    assert flow_metadata(path) == {"category": "cello", "steps": res.steps}


# ------------------------------------------------------------------------------------------------ training loop
def image_data(n=24, k=3, seed=0):
    rng = np.random.default_rng(seed)
    items = synthetic_items(n, seed=seed)
    crops = rng.integers(0, 256, (n, 16, 16, 3), dtype=np.uint8)
    nb = np.stack([rng.permutation(n)[:k] for _ in range(n)])
    nb[0, 1] = -1
    dist = rng.uniform(0, 0.08, (n, k)).astype(np.float32)
    return FlowData(items, crops, nb, dist)


class Interrupted(Exception):
    pass


@pytest.mark.slow
def test_resume_from_checkpoint_matches_uninterrupted(tmp_path):
    data, val = image_data(), image_data(8, seed=1)
    mc = small_config(condition="image", cond_dropout=0.3)  # dropout draws are seeded per step too
    tc = TC(batch_size=4, epochs=2, log_every=2, checkpoint_every=4, neighbours_per_anchor=2)
    full = train_flow(
        data, val, mc, tc, checkpoint_path=tmp_path / "a.ckpt", curve_path=tmp_path / "a.png", num_threads=1
    )
    assert full.steps == 12 and full.resumed_from is None
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"train_nll", "val_nll", "val_nll_weighted", "epoch", "step"} <= set(full.history[-1])

    seen = []

    def crash(step, metrics):
        seen.append(step)
        if step == 10 and seen.count(10) == 1:
            raise Interrupted  # killed between the checkpoints at 8 and 12

    with pytest.raises(Interrupted):
        train_flow(data, val, mc, tc, checkpoint_path=tmp_path / "b.ckpt", callback=crash, num_threads=1)
    torch.manual_seed(1234)  # another process: the global generator is elsewhere (dropout must not depend on it)
    again = train_flow(data, val, mc, tc, checkpoint_path=tmp_path / "b.ckpt", callback=crash, num_threads=1)
    assert again.resumed_from == 8 and again.steps == 12
    assert seen == [2, 4, 6, 8, 10, 10, 12]
    for (k, a), (_, b) in zip(full.model.state_dict().items(), again.model.state_dict().items()):
        assert torch.equal(a, b), k
    assert again.history == full.history
    # a finished run is not redone; changed settings start over
    done = train_flow(data, val, mc, tc, checkpoint_path=tmp_path / "b.ckpt", num_threads=1)
    assert done.resumed_from == 12 and done.steps_per_s == 0.0
    other = train_flow(
        data, val, mc, TC(**{**tc.to_dict(), "lr": 2e-4}), checkpoint_path=tmp_path / "b.ckpt", num_threads=1
    )
    assert other.resumed_from is None and other.steps == 12


def test_loss_weights_neighbours_and_conditions_them_on_the_anchor():
    items = synthetic_items(6)
    rng = np.random.default_rng(3)
    crops = rng.integers(0, 256, (6, 16, 16, 3), dtype=np.uint8)
    nb = np.array([[1, 2]] + [[-1, -1]] * 5)
    dist = np.array([[0.0, 1.0]] + [[0, 0]] * 5, np.float32)  # neighbour 2 is 1 m away: weight ~ 0
    data = _Tensors(FlowData(items, crops, nb, dist), torch.device("cpu"))
    model = perturbed(HOIFlow(small_config(dim=items.shape[1] * 3, condition="image")))
    cfg = TC(noise=0.0, augment=AugmentConfig(enabled=False))
    with torch.no_grad():
        nll, w, valid = _batch_nll(model, data, torch.tensor([0]), torch.Generator(), cfg, train=True)
        assert w[0].tolist() == pytest.approx([1.0, 1.0, 0.0], abs=1e-12)
        x = torch.as_tensor(items[[0, 1]])
        ref = -model.log_prob(x, np.repeat(crops[:1], 2, 0)) / 12  # both on the anchor's crop
        np.testing.assert_allclose(nll[0, :2].numpy(), ref.numpy(), rtol=1e-6)
        assert float(_weighted(nll, w)) == pytest.approx(float(ref.mean()), rel=1e-6)
        own_crop = -model.log_prob(x[1:], crops[1:2]) / 12
        assert abs(float(own_crop[0]) - float(ref[1])) > 1e-4  # the condition matters


# ------------------------------------------------------------------------------------------------ crops
def test_square_crop_hand_made():
    img = np.zeros((100, 200, 3), np.uint8)
    img[..., 0] = np.arange(200)[None, :]  # red = column
    img[..., 1] = np.arange(100)[:, None]  # green = row
    # union (40, 20, 90, 80): 50 x 60, side 72 at (65, 50) -> columns 29..100, rows 14..85
    assert square_box([40, 20, 60, 80], [50, 30, 90, 50]) == (65.0, 50.0, pytest.approx(72.0))
    crop = square_crop(img, [40, 20, 60, 80], [50, 30, 90, 50], size=72)
    np.testing.assert_array_equal(crop, img[14:86, 29:101])
    # leaving the image: black padding; resize halves
    edge = square_crop(img, [0, 0, 10, 10], None, size=6, scale=1.2)  # side 12 at (5, 5): rows/cols -1..10
    assert edge.shape == (6, 6, 3)
    assert edge[0, 0, 2] == 0 and edge[0, 0].tolist() == [0, 0, 0]
    small = square_crop(img, [40, 20, 60, 80], [50, 30, 90, 50], size=36)
    np.testing.assert_allclose(
        small[..., 0].astype(float), img[14:86, 29:101, 0].reshape(36, 2, 36, 2).mean((1, 3)), atol=1
    )


def test_augment_crops():
    rng = np.random.default_rng(0)
    crops = rng.integers(0, 256, (5, 16, 16, 3), dtype=np.uint8)
    imgs = crops_to_tensor(crops)
    assert imgs.shape == (5, 3, 16, 16) and float(imgs.max()) <= 1.0
    still = AugmentConfig(shift=0, scale=0, rotation=0, colour=0)
    np.testing.assert_allclose(augment_crops(imgs, torch.Generator(), still).numpy(), imgs.numpy(), atol=1e-6)
    a = augment_crops(imgs, torch.Generator().manual_seed(1))
    b = augment_crops(imgs, torch.Generator().manual_seed(1))
    assert torch.equal(a, b) and a.shape == imgs.shape
    assert float((a - imgs).abs().mean()) > 0.05
    assert torch.equal(augment_crops(imgs, None, AugmentConfig(enabled=False)), imgs)


# ------------------------------------------------------------------------------------------------ weight
def test_neighbour_weight_values():
    assert neighbour_weight(0.0) == 1.0
    half = brentq(lambda d: neighbour_weight(d) - 0.5, 0.01, 0.2)
    assert half == pytest.approx(0.06400, abs=5e-5)  # 6.4 cm (the "about 5-6 cm" is w = 0.87 .. 0.63)
    assert neighbour_weight(0.05) == pytest.approx(0.8698, abs=1e-4)
    assert neighbour_weight(0.06) == pytest.approx(0.6282, abs=1e-4)
    assert neighbour_weight(0.10) == pytest.approx(11 * math.exp(-10), rel=1e-9)
    d = np.linspace(0, 0.2, 50)
    w = neighbour_weight(d)
    assert np.all(np.diff(w) <= 0) and w[-1] < 1e-60
    np.testing.assert_allclose(neighbour_weight(torch.as_tensor(d)).numpy(), w, rtol=1e-12)


# ------------------------------------------------------------------------------------------------ bad inputs
def test_bad_inputs():
    items = synthetic_items(8)
    mc = small_config(condition="none")
    tc = TC(batch_size=4)
    with pytest.raises(ValueError, match="at least 2 items"):
        train_flow(FlowData(items[:1], **no_neighbours(1)), None, mc, TC(batch_size=1))
    with pytest.raises(ValueError, match="batch_size"):
        train_flow(FlowData(items[:3], **no_neighbours(3)), None, mc, tc)
    with pytest.raises(ValueError, match="no neighbours"):
        train_flow(FlowData(items), None, mc, tc)
    with pytest.raises(ValueError, match="every entry is -1"):
        train_flow(FlowData(items, neighbours=-np.ones((8, 2), np.int64), distances=np.zeros((8, 2))), None, mc, tc)
    with pytest.raises(ValueError, match="crops"):
        train_flow(FlowData(items, **no_neighbours(8)), None, small_config(condition="image"), tc)
    with pytest.raises(ValueError, match="dim"):
        train_flow(FlowData(items, **no_neighbours(8)), None, small_config(dim=9, condition="none"), tc)
    with pytest.raises(ValueError, match=r"\[-1, 8\)"):
        FlowData(items, neighbours=np.full((8, 2), 8), distances=np.zeros((8, 2)))
    with pytest.raises(ValueError, match="together"):
        FlowData(items, neighbours=np.zeros((8, 2), np.int64))
    with pytest.raises(ValueError, match="NaN"):
        FlowData(np.full((4, 4, 3), np.nan))
    with pytest.raises(ValueError, match="finite"):
        FlowData(items, neighbours=np.zeros((8, 1), np.int64), distances=np.full((8, 1), np.nan))
    with pytest.raises(ValueError, match="crops"):
        FlowData(items, crops=np.zeros((8, 16, 16, 3), np.float32))
    with pytest.raises(ValueError, match="coupling"):
        FlowConfig(dim=12, coupling="spline")
    with pytest.raises(ValueError, match="condition"):
        FlowConfig(dim=12, condition="text")
    with pytest.raises(ValueError, match="unknown"):
        FlowConfig.from_dict({"dim": 12, "widht": 3})
    with pytest.raises(ValueError, match="batch_size"):
        TC(batch_size=0)
    model = HOIFlow(small_config(condition="image"))
    with pytest.raises(ValueError, match="cond is required"):
        model.log_prob(torch.zeros(2, 12))
    with pytest.raises(ValueError, match=r"\(\.\.\., 12\)"):
        model.log_prob(torch.zeros(2, 5), torch.zeros(2, 16, 16, 3, dtype=torch.uint8))
    with pytest.raises(ValueError, match="B = 3"):
        model.log_prob(torch.zeros(2, 12), torch.zeros(3, 16, 16, 3, dtype=torch.uint8))
    with pytest.raises(ValueError, match="unconditional"):
        HOIFlow(mc).log_prob(torch.zeros(2, 12), torch.zeros(2, 12))
    img = np.zeros((10, 10, 3), np.uint8)
    with pytest.raises(ValueError, match="uint8"):
        square_crop(img.astype(float), [0, 0, 5, 5], None)
    with pytest.raises(ValueError, match="x2 >= x1"):
        square_crop(img, [5, 0, 0, 5], None)
    with pytest.raises(ValueError, match="NaN"):
        square_crop(img, [0, 0, 5, 5], [np.nan, 0, 1, 1])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_trains_on_cuda_when_available():
    res = train_flow(image_data(), None, small_config(condition="image"), TC(batch_size=4, epochs=1))
    assert res.device.startswith("cuda")
    assert next(res.model.parameters()).is_cuda


# ------------------------------------------------------------------------------------------------ model selection
def diverging_data():
    """Train on one rigid layout, validate on another: the validation NLL first falls, then rises."""
    train = FlowData(synthetic_items(32, seed=0), **no_neighbours(32))
    val = FlowData(synthetic_items(16, seed=7))
    return train, val


@pytest.mark.slow
def test_best_validation_weights_are_returned_and_resume_keeps_them(tmp_path):
    from hoi.flow.train import _validate

    train, val = diverging_data()
    mc = small_config(condition="none", width=32)
    tc = TC(batch_size=8, epochs=60, lr=1e-2, log_every=4, checkpoint_every=8, select_best=True)
    res = train_flow(train, val, mc, tc, num_threads=1)
    vals = [h["val_nll"] for h in res.history]
    i = int(np.argmin(vals))
    assert res.best_step == res.history[i]["step"] and res.best_val_nll == vals[i]
    assert res.best_step < res.steps and vals[-1] > vals[i] + 0.5  # the setting does overfit
    # the returned weights are the best-validation state: their validation NLL is the best, not the last
    again = _validate(res.model, _Tensors(val, torch.device("cpu")), tc)["val_nll"]
    assert again == pytest.approx(vals[i], abs=1e-6) and abs(again - vals[-1]) > 0.5
    last = train_flow(train, val, mc, TC(**{**tc.to_dict(), "select_best": False}), num_threads=1)
    assert _validate(last.model, _Tensors(val, torch.device("cpu")), tc)["val_nll"] == pytest.approx(vals[-1], abs=1e-6)

    # interrupted between checkpoints after the best step, then resumed: the same selected weights, bit for bit
    stop_at = res.best_step + 2 * tc.log_every + 4

    def crash(step, metrics):
        if step == stop_at:
            raise Interrupted

    with pytest.raises(Interrupted):
        train_flow(train, val, mc, tc, checkpoint_path=tmp_path / "c.pt", callback=crash, num_threads=1)
    resumed = train_flow(train, val, mc, tc, checkpoint_path=tmp_path / "c.pt", num_threads=1)
    assert resumed.resumed_from is not None and resumed.best_step == res.best_step
    for (k, a), (_, b) in zip(res.model.state_dict().items(), resumed.model.state_dict().items()):
        assert torch.equal(a, b), k


def test_patience_stops_early_and_a_stopped_run_is_not_continued(tmp_path):
    train, val = diverging_data()
    mc = small_config(condition="none", width=32)
    tc = TC(batch_size=8, epochs=60, lr=1e-2, log_every=4, checkpoint_every=1000, patience=3)
    res = train_flow(train, val, mc, tc, checkpoint_path=tmp_path / "c.pt", num_threads=1)
    assert res.stopped_early and res.steps == res.best_step + 3 * tc.log_every < 60 * 4
    again = train_flow(train, val, mc, tc, checkpoint_path=tmp_path / "c.pt", num_threads=1)
    assert again.resumed_from == res.steps and again.steps == res.steps and again.best_step == res.best_step
    with pytest.raises(ValueError, match="patience"):
        train_flow(train, None, mc, tc)
    with pytest.raises(ValueError, match="patience"):
        TC(patience=0)


def test_weight_decay_uses_adamw_and_noise_settings(tmp_path):
    train, val = diverging_data()
    mc = small_config(condition="none")
    base = dict(batch_size=8, epochs=1, lr=1e-3, log_every=4)
    plain = train_flow(train, val, mc, TC(**base), num_threads=1).model.state_dict()
    decayed = train_flow(
        train, val, mc, TC(**base, weight_decay=1.0), checkpoint_path=tmp_path / "c.pt", num_threads=1
    ).model.state_dict()
    group = torch.load(tmp_path / "c.pt", weights_only=True)["optimizer"]["param_groups"][0]
    assert group["weight_decay"] == 1.0 and group.get("decoupled_weight_decay", True) is True
    # decoupled decay shrinks every matrix towards 0 (lr * wd per step); gradients are unchanged by it
    k = next(k for k, v in plain.items() if v.ndim == 2 and k.endswith("weight") and float(v.abs().sum()) > 0)
    assert float(decayed[k].norm()) < float(plain[k].norm())
    from hoi.flow.train import _noise_std

    std = _noise_std(TC(noise=0.04, camera_noise=0.3, val_noise=1e-3), 12, train=True)
    assert std[:9].tolist() == [0.04] * 9 and std[9:].tolist() == [0.3] * 3
    assert _noise_std(TC(noise=0.04, val_noise=1e-3), 12, train=False).tolist() == [1e-3] * 12
    assert _noise_std(TC(noise=0.0), 12, train=True) is None
    model = HOIFlow(small_config(condition="image", cond_dropout=0.5))
    x, c = torch.zeros(3, 12), torch.zeros(3, 16, 16, 3, dtype=torch.uint8) + 100
    model.train()
    with torch.no_grad():
        model(x * 0 + 1, c)  # actnorm initialisation
        model.eval()
        ref = model.log_prob(x, c)
        assert torch.equal(model.log_prob(x, c), ref)  # no dropout in eval mode
    with pytest.raises(ValueError, match="cond_dropout"):
        small_config(cond_dropout=1.0)


# ------------------------------------------------------------------------------------------------ supervision modes
def test_3d_virtual_views_pass_through_the_true_points_and_follow_relabellings():
    from hoi.items.augment import MIRROR, anchor_layouts, augment
    from hoi.items.views import virtual_views

    rng = np.random.default_rng(0)
    names = ["l_hip", "r_hip", "head", "end_left", "end_right"]
    L = rng.normal(0, 0.5, (4, 5, 3))
    a, e = rng.uniform(0, 2 * np.pi, (4, 6)), rng.uniform(-0.1, 0.6, (4, 6))
    C = 2.5 * np.stack([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)], -1)
    V = virtual_views(L, C)
    assert V.shape == (4, 6, 6, 3) and V.dtype == np.float32
    d, t = V[..., :5, :].astype(np.float64), V[..., 5, :].astype(np.float64)
    np.testing.assert_allclose(t, C, atol=1e-6)
    to_point = L[:, None] - t[..., None, :]
    np.testing.assert_allclose(np.linalg.norm(np.cross(to_point, d), axis=-1), 0, atol=2e-6)  # the rays hit the points
    assert (np.einsum("...k,...k->...", to_point, d) > 0).all()  # in front of the camera
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1, atol=1e-6)
    # rows relabelled or mirrored like KNN-table rows: their views are the relabelled / mirrored views
    perms = np.array([[1, 0]])  # the object's two ends swap
    kinds = ["orig", "perm1", "flip", "flip+perm1"]
    A = anchor_layouts(np.repeat(L[:1], 4, 0), kinds, names, perms)
    np.testing.assert_allclose(A[0], L[0])
    np.testing.assert_allclose(A[1], L[0][[0, 1, 2, 4, 3]])
    np.testing.assert_allclose(A[2], L[0][[1, 0, 2, 4, 3]] @ MIRROR)  # l/r swapped, then mirrored
    aug, _, aug_kinds = augment(V[0, :1].astype(np.float64), names, perms, flip=True)
    for j, kind in enumerate(kinds):
        cam = C[0, :1] @ MIRROR if kind.startswith("flip") else C[0, :1]
        mine = virtual_views(A[j : j + 1], cam[None])[0, 0]
        np.testing.assert_allclose(mine, aug[list(aug_kinds).index(kind)], atol=1e-6)
    with pytest.raises(ValueError, match="kinds"):
        anchor_layouts(L[:1], ["perm3"], names, perms)


def _tiny_world(tmp_path, n_videos=6, frames=4, seed=0, truth_name="gt.parquet", unique_archetypes=False):
    """Annotation tables of basketball videos from 2 true layouts, each video one camera, and the world's truth."""
    from hoi.geometry import look_at
    from hoi.io import write_table
    from hoi.tables.annotations import SCHEMA, VERSION

    rng = np.random.default_rng(seed)
    layouts = [rng.normal(0, 0.4, (23, 3)) for _ in range(2)]
    paths, truth = [], {k: [] for k in ("video", "frame_id", "archetype", "joints_3d", "obj_kps_3d", "cam_R", "cam_T")}
    for v in range(n_videos):
        az = 2 * np.pi * v / n_videos + 0.3
        eye = np.array([3 * np.sin(az), 0.3 + 0.1 * v, 3 * np.cos(az)])
        X = layouts[v % 2][None] + rng.normal(0, 0.005, (frames, 23, 3))
        items = points_to_25d(torch.as_tensor(X), torch.as_tensor(eye).expand(frames, 3)).numpy()
        R = look_at(torch.as_tensor(eye), torch.zeros(3, dtype=torch.float64)).numpy()
        cols = {
            "video": [f"v{v}"] * frames,
            "frame_id": np.arange(frames),
            "kept": np.ones(frames, bool),
            "x25d": items,
            "person_box": np.tile([10.0, 10, 50, 90], (frames, 1)),
            "object_box": np.tile([30.0, 40, 45, 55], (frames, 1)),
        }
        write_table(tmp_path / f"v{v}.parquet", cols, SCHEMA, VERSION, {"video": f"v{v}"})
        paths.append(tmp_path / f"v{v}.parquet")
        truth["video"] += [f"v{v}"] * frames
        truth["frame_id"].append(np.arange(frames))
        truth["archetype"] += [f"a{v if unique_archetypes else v % 2}"] * frames
        truth["joints_3d"].append(X[:, :22])
        truth["obj_kps_3d"].append(X[:, 22:])
        truth["cam_R"].append(np.repeat(R[None], frames, 0))
        truth["cam_T"].append(np.repeat((-R @ eye)[None], frames, 0))
    truth = {k: (np.concatenate(v) if isinstance(v[0], np.ndarray) else v) for k, v in truth.items()}
    write_table(tmp_path / truth_name, truth, "truth", 1, {"category": "basketball", "archetypes": ["a0", "a1"]})
    return paths, {f"v{v}": tmp_path / truth_name for v in range(n_videos)}  # one truth table shared by the videos


TINY_KNN = {
    "k": 4,
    "mode": "plain",
    "n_iters": 10,
    "delta": 0.001,
    "similarity_threshold": 0.0,
    "alpha": 0.5,
    "max_distance": None,
    "flip": True,
    "permutations": True,
    "shrink_k": True,
}
TINY_FLOW = {
    "supervision": "2d-knn",
    "condition": "none",
    "coupling": "affine",
    "depth": 2,
    "width": 16,
    "image_size": 32,
    "batch_size": 4,
    "neighbours_per_anchor": 2,
    "epochs": 2,
    "max_steps": 6,
    "lr": 1e-3,
    "log_every": 3,
    "checkpoint_every": 3,
    "noise": 0.03,
    "val_noise": 1e-3,
    "virtual_views": 5,
}


@pytest.mark.slow
def test_3d_and_2d_gt_supervision_train_from_their_sources(tmp_path):
    from hoi.flow import flow_metadata
    from hoi.items.augment import MIRROR, mirror_permutation
    from hoi.knn.stage import category_knn
    from hoi.prior.stage import category_flow, virtual_view_data
    from hoi.tables.knn import read_knn

    paths, truth = _tiny_world(tmp_path)
    train = paths[:4]  # the rest are the test videos, which the flow never reads
    category_knn("basketball", train, tmp_path / "knn.parquet", dict(TINY_KNN))
    category_knn("basketball", train, tmp_path / "knn_gt.parquet", {**TINY_KNN, "mode": "gt"}, truth=truth)
    run = lambda knn, out, **kw: category_flow(
        "basketball",
        tmp_path / knn,
        train,
        {},  # noqa: E731 (no frames: the flow is not image-conditioned)
        tmp_path / f"{out}.pt",
        tmp_path / f"{out}.png",
        {**TINY_FLOW, **kw.pop("settings", {})},
        **kw,
    )

    # 2d-gt: the gt-mode table's neighbours (same archetype, other videos)
    gt_table, gt_meta = read_knn(tmp_path / "knn_gt.parquet")
    assert gt_meta["mode"] == "gt"
    # the same anchor rows as the 2d-knn table, flips included; a mirrored row's neighbours are mirrored rows
    plain, _ = read_knn(tmp_path / "knn.parquet")
    rows = lambda t: list(zip(t["video"], t["frame_id"].tolist(), t["kind"]))  # noqa: E731
    assert rows(gt_table) == rows(plain) and any(k.startswith("flip") for k in gt_table["kind"])
    assert (gt_table["neighbours"] >= 0).any()
    for i, nb in enumerate(gt_table["neighbours"]):
        for j in nb[nb >= 0]:
            assert gt_table["kind"][j].startswith("flip") == gt_table["kind"][i].startswith("flip")
    s = run("knn_gt.parquet", "gt", settings={"supervision": "2d-gt"})
    held = [v != s["validation"] for v in gt_table["video"]]  # one train video validates
    assert s["steps"] == 6 and s["items"] == sum(held) and flow_metadata(tmp_path / "gt.pt")["knn_mode"] == "gt"
    with pytest.raises(ValueError, match="needs a KNN table built in mode 'gt'"):
        run("knn.parquet", "bad", settings={"supervision": "2d-gt"})
    with pytest.raises(ValueError, match="needs a KNN table built in mode 'paper' or 'plain'"):
        run("knn_gt.parquet", "bad", settings={"supervision": "2d-knn"})
    # a world where no archetype is seen in two train videos: no gt neighbour at all, the anchors alone train
    _, lonely = _tiny_world(tmp_path, truth_name="lonely.parquet", unique_archetypes=True)
    category_knn("basketball", train, tmp_path / "knn_lonely.parquet", {**TINY_KNN, "mode": "gt"}, truth=lonely)
    assert (read_knn(tmp_path / "knn_lonely.parquet")[0]["neighbours"] < 0).all()
    s = run("knn_lonely.parquet", "lonely", settings={"supervision": "2d-gt"})
    assert s["steps"] == 6 and s["neighbours_valid_fraction"] == 0.0

    # 3d: virtual views of each anchor row's true 3D keypoints (mirrored for flipped rows)
    table, meta = read_knn(tmp_path / "knn.parquet")
    pool, nb, info = virtual_view_data("basketball", table, meta, truth, 5, 0)
    n_rows = len(table["item"])
    assert pool.shape == (n_rows * 5, 24, 3) and nb.shape == (n_rows, 5) and info["virtual_views"] == 5
    true = {(f"v{v}", f): None for v in range(4) for f in range(4)}
    from hoi.io import read_table

    gt, _ = read_table(truth["v0"], "truth")
    for i, (v, f, kind) in enumerate(zip(table["video"], table["frame_id"], table["kind"])):
        row = [j for j in range(len(gt["video"])) if gt["video"][j] == v and gt["frame_id"][j] == f][0]
        X = np.concatenate([gt["joints_3d"][row], gt["obj_kps_3d"][row]])
        if kind == "flip":
            X = X[mirror_permutation(meta["keypoint_names"])] @ MIRROR
        views = pool[nb[i]].astype(np.float64)
        to_point = X[None] - views[:, -1:, :]
        np.testing.assert_allclose(np.linalg.norm(np.cross(to_point, views[:, :-1]), axis=-1), 0, atol=1e-5)
        assert (np.einsum("vnk,vnk->vn", to_point, views[:, :-1]) > 0).all()
        true[(v, int(f))] = True
    assert all(true.values())
    s3 = run("knn.parquet", "3d", settings={"supervision": "3d"}, truth=truth)
    assert s3["steps"] == 6 and s3["virtual_views"] == 5 and flow_metadata(tmp_path / "3d.pt")["supervision"] == "3d"
    with pytest.raises(FileNotFoundError, match="truth tables"):
        run("knn.parquet", "bad", settings={"supervision": "3d"})


@pytest.mark.slow
def test_the_flow_validates_on_held_out_train_videos_and_never_reads_a_test_video(tmp_path):
    from hoi.flow import flow_metadata
    from hoi.knn.stage import category_knn
    from hoi.prior.stage import category_flow, subset_knn, validation_videos
    from hoi.tables.knn import read_knn

    paths, _ = _tiny_world(tmp_path)
    train, test = paths[:4], paths[4:]
    for p in test:  # a test video's file is garbage: the flow job must not open it (it is not even given)
        p.write_bytes(b"not a parquet file")
    category_knn("basketball", train, tmp_path / "knn.parquet", dict(TINY_KNN))
    table, _ = read_knn(tmp_path / "knn.parquet")
    s = category_flow(
        "basketball",
        tmp_path / "knn.parquet",
        train,
        {},
        tmp_path / "f.pt",
        tmp_path / "c.png",
        {**TINY_FLOW, "validation_videos": 1},
        cameras_path=tmp_path / "cam.png",
    )
    held = s["validation"]
    assert held in {"v0", "v1", "v2", "v3"} and s["val_frames"] == 4
    assert flow_metadata(tmp_path / "f.pt")["validation_videos"] == [held]
    assert s["items"] == sum(v != held for v in table["video"])  # its items (and their flips) left the training set
    # the choice is seeded and whole videos: the same videos for the same seed, two distinct ones for n = 2
    assert validation_videos(table, 1, 0, "basketball") == [held]
    two = validation_videos(table, 2, 0, "basketball")
    assert len(set(two)) == 2 and set(two) <= {"v0", "v1", "v2", "v3"}
    three = validation_videos(table, 3, 0, "basketball")  # 4 videos: two stay to train on
    assert len(three) == 2 and validation_videos(table, 3, 0, "basketball", min_train=4) == []
    assert validation_videos(table, 0, 0, "basketball") == []
    sub = subset_knn(table, np.array([v != held for v in table["video"]]))
    kept_ids = np.flatnonzero([v != held for v in table["video"]])
    for i, row in enumerate(sub["neighbours"]):  # renumbered: the same neighbours, or -1 where they were held out
        old = table["neighbours"][kept_ids[i]]
        expect = [int(np.flatnonzero(kept_ids == j)[0]) if j in kept_ids else -1 for j in old if j >= 0]
        assert [int(j) for j in row if j >= 0] == [j for j in expect if j >= 0]
    # without validation the last weights are kept and nothing is held out
    s0 = category_flow(
        "basketball",
        tmp_path / "knn.parquet",
        train,
        {},
        tmp_path / "g.pt",
        tmp_path / "g.png",
        {**TINY_FLOW, "validation_videos": 0},
    )
    assert s0["validation"] == "" and s0["items"] == len(table["item"]) and s0["val_nll_best"] is None


@pytest.mark.slow
def test_bad_supervision_and_variant_names_fail_clearly(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    from hoi.config import ConfigError, load_config_file, validate_config
    from hoi.prior.stage import category_flow
    from hoi.settings.flow import check_supervision, supervision_needs, variant_settings

    root = Path(__file__).resolve().parents[1]
    schema = root / "workflow/schemas/config.schema.yaml"
    with pytest.raises(ValueError, match="unknown flow supervision '4d'"):
        check_supervision("4d", "paper")
    with pytest.raises(ValueError, match="unknown flow supervision '4d'"):  # before looking for any file
        category_flow(
            "basketball",
            tmp_path / "knn.parquet",
            [],
            {},
            tmp_path / "f.pt",
            tmp_path / "c.png",
            {**TINY_FLOW, "supervision": "4d"},
        )
    with pytest.raises(ValueError, match="unknown flow settings"):
        category_flow(
            "basketball",
            tmp_path / "knn.parquet",
            [],
            {},
            tmp_path / "f.pt",
            tmp_path / "c.png",
            {**TINY_FLOW, "widht": 3},
        )
    assert supervision_needs({"supervision": "3d"}) == {"knn": None, "truth": ["supervision '3d'"]}
    assert supervision_needs({"supervision": "2d-gt"}) == {"knn": "gt", "truth": ["supervision '2d-gt'"]}
    assert supervision_needs({"supervision": "2d-knn", "annotations": "oracle", "condition": "archetype"}) == {
        "knn": "oracle",
        "truth": ["annotations 'oracle'", "condition 'archetype'"],
    }
    assert supervision_needs({"supervision": "2d-knn"}) == {"knn": None, "truth": []}
    with pytest.raises(ValueError, match="is not built"):
        supervision_needs({"supervision": "2d-gt", "annotations": "oracle"})
    with pytest.raises(ValueError, match="unknown flow annotations"):
        supervision_needs({"supervision": "2d-knn", "annotations": "guessed"})

    raw = yaml.safe_load((root / "config/config.yaml").read_text())
    cfg = load_config_file(root / "config/config.yaml", schema)
    assert variant_settings(cfg, "cello", "additive") == {**variant_settings(cfg, "cello"), "coupling": "additive"}
    cfg["flow"]["per_category"] = {"cello": {"width": 32}}
    assert variant_settings(cfg, "cello", "sup-3d")["width"] == 32  # variants apply on top of per_category
    with pytest.raises(ValueError, match="unknown flow variant 'nosuch'"):
        variant_settings(cfg, "cello", "nosuch")
    for bad, message in (
        ({"bicycle": {}}, "should not be valid"),
        ({"bad name": {}}, "does not match"),
        ({"x": {"coupling": "spline"}}, "'spline' is not one of"),
        ({"x": {"supervision": "4d"}}, "'4d' is not one of"),
        ({"x": {"widht": 3}}, "Additional properties"),
    ):
        with pytest.raises(ConfigError, match=message):
            validate_config({**raw, "flow": {**raw["flow"], "variants": bad}}, schema)

    # the DAG: a variant that is not configured has no rule; configured ones plan one job per category
    tiny = yaml.safe_load((root / "config/test.yaml").read_text())
    tiny["results"] = str(tmp_path / "results")
    tiny["flow"]["variants"] = {"add": {"coupling": "additive"}, "gt2d": {"supervision": "2d-gt"}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(tiny))
    cmd = [
        str(Path(sys.executable).with_name("snakemake")),
        "-n",
        "--nolock",
        "--cores",
        "1",
        "--snakefile",
        str(root / "Snakefile"),
        "--configfile",
        str(tmp_path / "c.yaml"),
        "--",
    ]
    ok = subprocess.run(cmd + ["flow_variants"], cwd=root, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr[-2000:]
    counts = {p[0]: int(p[1]) for p in (ln.split() for ln in ok.stdout.splitlines()) if len(p) == 2 and p[1].isdigit()}
    n_variants = len(
        set(raw["flow"]["variants"]) | set(tiny["flow"]["variants"])
    )  # --configfile merges into config.yaml
    assert counts["flow_variant"] == n_variants * 2 and counts["knn_variant"] == 4, counts  # gt and oracle
    bad = subprocess.run(
        cmd + [str(tmp_path / "results/flow/nosuch/basketball.pt")],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode != 0 and "No rule to produce" in bad.stdout + bad.stderr
    assert not (tmp_path / "results").exists()


# ------------------------------------------------------------------------------------------------ faults
_KILLABLE_TRAINING = """
import sys, time
import numpy as np, torch
from hoi.flow import FlowConfig, FlowData, TrainConfig, train_flow

rng = np.random.default_rng(0)
x = (rng.normal(size=(96, 4, 3)) * [0.3, 0.2, 1.0]).astype(np.float32)
nb = np.stack([rng.permutation(96)[:3] for _ in range(96)])
train = FlowData(x[:80], neighbours=nb[:80] % 80, distances=np.full((80, 3), 0.01, np.float32))
val = FlowData(x[80:], neighbours=np.zeros((16, 0), np.int64), distances=np.zeros((16, 0), np.float32))
cfg = FlowConfig(dim=12, condition="none", depth=2, width=16)
tc = TrainConfig(batch_size=8, max_steps=60, epochs=1000, log_every=2, checkpoint_every=4, patience=None,
                 neighbours_per_anchor=2, noise=0.01, val_noise=0.001)
pause = float(sys.argv[3])
res = train_flow(train, val, cfg, tc, checkpoint_path=sys.argv[1], num_threads=1,
                 callback=lambda step, m: time.sleep(pause))
torch.save(res.model.state_dict(), sys.argv[2])
print("resumed_from", res.resumed_from, "steps", res.steps, flush=True)
"""


@pytest.mark.slow
def test_kill_9_of_a_flow_job_midway_resumes_to_the_same_weights_bit_for_bit(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "train.py"
    script.write_text(_KILLABLE_TRAINING)
    run = lambda ckpt, out, pause: [sys.executable, str(script), str(ckpt), str(out), str(pause)]  # noqa: E731
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        run(tmp_path / "a.ckpt", tmp_path / "a.pt", 0.5), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    t0 = time.time()
    while not (tmp_path / "a.ckpt").exists() and time.time() - t0 < 120 and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(1.2)  # a few more steps past the checkpoint: they are lost with the kill
    assert proc.poll() is None, proc.communicate()[1][-2000:]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL and not (tmp_path / "a.pt").exists()
    resumed = subprocess.run(
        run(tmp_path / "a.ckpt", tmp_path / "a.pt", 0), env=env, capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    start = int(resumed.stdout.split("resumed_from")[1].split()[0])
    assert 0 < start < 60, resumed.stdout
    fresh = subprocess.run(
        run(tmp_path / "b.ckpt", tmp_path / "b.pt", 0), env=env, capture_output=True, text=True, timeout=300
    )
    assert fresh.returncode == 0 and "resumed_from None" in fresh.stdout, fresh.stderr[-2000:]
    a = torch.load(tmp_path / "a.pt", weights_only=True)
    b = torch.load(tmp_path / "b.pt", weights_only=True)
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]


# ------------------------------------------------------------------------------------------------ the oracles
def test_archetype_labels_and_encoder():
    from hoi.flow.encoders import ArchetypeEncoder
    from hoi.tables.truth import archetype_labels

    names = ["spin", "dribble", "shot"]
    got = archetype_labels(names, [names[0], names[1], names[0]], [False, True, True])
    assert got.tolist() == [0, 3, 1]  # 2 a + mirrored, a in the vocabulary's order
    with pytest.raises(ValueError, match=r"archetypes \['dunk-from-mars'\] are not among"):
        archetype_labels(names, ["dunk-from-mars"], [False])
    enc = ArchetypeEncoder(4, 8)
    assert enc(torch.tensor([0, 3, 1])).shape == (3, 8)
    with pytest.raises(ValueError, match="integers"):
        enc(torch.tensor([0.0, 1.0]))
    with pytest.raises(ValueError, match=r"in \[0, 4\)"):
        enc(torch.tensor([4]))
    with pytest.raises(ValueError, match="n_archetypes >= 1"):
        FlowConfig(dim=12, condition="archetype")
    model = perturbed(HOIFlow(small_config(condition="archetype", n_archetypes=2)).double(), scale=0.3).eval()
    x = torch.randn(1, 12, dtype=torch.float64).expand(4, 12)
    lp = model.log_prob(x, torch.tensor([0, 1, 2, 3])).detach()
    assert lp.shape == (4,) and len(set(np.round(lp.numpy(), 6))) == 4  # the label conditions the density


@pytest.mark.slow
def test_true_items_and_the_oracle_grouping_and_flow(tmp_path):
    """``true_items`` are the truth's 2.5D items (closed form here: the tiny world's annotations are exact); the
    ``oracle`` KNN grouping groups them instead of noisy annotated ones; a flow with both oracles trains."""
    from hoi.io import read_table, write_table
    from hoi.items.views import true_items
    from hoi.knn.stage import category_knn
    from hoi.prior.stage import category_flow
    from hoi.synth import load_archetypes
    from hoi.tables.annotations import SCHEMA as ANN
    from hoi.tables.knn import read_knn

    paths, truth = _tiny_world(tmp_path)
    rows = [read_table(p, ANN)[0] for p in paths]
    video = np.concatenate([r["video"] for r in rows]).astype(str)
    fid = np.concatenate([r["frame_id"] for r in rows])
    exact = np.concatenate([r["x25d"] for r in rows])
    np.testing.assert_allclose(true_items(truth, video, fid), exact, atol=1e-6)
    # the world's archetype names (the truth's vocabulary), and annotations with an error the oracle does not have
    gt, gmeta = read_table(truth["v0"], "truth")
    names = [a.name for a in load_archetypes("basketball")]
    gt["archetype"] = [names[int(a[1:]) % len(names)] for a in gt["archetype"]]
    write_table(truth["v0"], gt, "truth", 1, {**gmeta, "archetypes": names})
    rng = np.random.default_rng(5)
    for p in paths:
        cols, meta = read_table(p, ANN)
        x = np.array(cols["x25d"])
        x[:, :-1] += rng.normal(0, 0.05, x[:, :-1].shape)
        write_table(p, {**cols, "x25d": x}, ANN, 1, meta)
    train = paths[:4]
    settings = {**TINY_KNN, "flip": False, "permutations": False}
    category_knn("basketball", train, tmp_path / "knn.parquet", settings, truth=truth)
    category_knn("basketball", train, tmp_path / "oracle.parquet", {**settings, "annotations": "oracle"}, truth=truth)
    plain, _ = read_knn(tmp_path / "knn.parquet")
    oracle, meta = read_knn(tmp_path / "oracle.parquet")
    want = true_items(truth, np.asarray(oracle["video"]).astype(str), oracle["frame_id"])
    np.testing.assert_allclose(oracle["x25d"], want, atol=1e-6)
    assert np.abs(plain["x25d"] - want).max() > 0.01 and meta["settings"]["annotations"] == "oracle"
    run = lambda knn, s: category_flow(
        "basketball",
        tmp_path / knn,
        train,
        {},
        tmp_path / "f.pt",  # noqa: E731
        tmp_path / "c.png",
        {**TINY_FLOW, "validation_videos": 1, **s},
        truth=truth,
    )
    out = run("oracle.parquet", {"annotations": "oracle", "condition": "archetype"})
    assert out["steps"] > 0 and load_flow(tmp_path / "f.pt").config.n_archetypes == len(names)
    with pytest.raises(ValueError, match="needs the KNN table built on the true items"):
        run("knn.parquet", {"annotations": "oracle"})


# ------------------------------------------------------------------------------------------------ ResNet encoder
@pytest.mark.parametrize(
    "kind,total",  # torchvision's published parameter counts of the ImageNet models, minus the 1000-way fc layer
    [("resnet18", 11_689_512 - 513_000), ("resnet34", 21_797_672 - 513_000), ("resnet50", 25_557_032 - 2_049_000)],
)
def test_resnet_backbones_have_torchvisions_sizes(kind, total):
    from hoi.flow.encoders import ResNetEncoder

    enc = ResNetEncoder(kind, 32, 16)
    assert sum(p.numel() for p in enc.backbone.parameters()) == total
    keys = set(enc.backbone.state_dict())
    assert {"conv1.weight", "bn1.running_var", "layer1.0.conv1.weight", "layer2.0.downsample.0.weight"} <= keys
    out = enc(torch.randint(0, 255, (2, 32, 32, 3), dtype=torch.uint8))
    assert out.shape == (2, 16)
    with pytest.raises(ValueError, match="images must be"):
        enc(torch.zeros(2, 3, 40, 40))
    with pytest.raises(ValueError, match="kind must be"):
        ResNetEncoder("resnet101", 32, 16)


def test_resnet_encoder_loads_a_torchvision_state_dict_the_test_writes(tmp_path):
    from hoi.flow.encoders import ResNetEncoder

    src = ResNetEncoder("resnet18", 32, 8)
    g = torch.Generator().manual_seed(0)
    sd = {
        f"module.{k}": torch.randn(v.shape, generator=g) if v.is_floating_point() else v
        for k, v in src.backbone.state_dict().items()
    }
    sd["module.fc.weight"], sd["module.fc.bias"] = torch.randn(1000, 512), torch.randn(1000)  # ignored
    torch.save({"state_dict": sd}, tmp_path / "r18.pth")
    enc = ResNetEncoder("resnet18", 32, 8)
    enc.load_backbone(tmp_path / "r18.pth")
    for k, v in enc.backbone.state_dict().items():
        assert torch.equal(v, sd[f"module.{k}"]), k
    torch.save({k: v for k, v in sd.items() if "layer4" not in k}, tmp_path / "bad.pth")
    with pytest.raises(ValueError, match=r"bad\.pth: not a torchvision resnet18 state dict \(missing \['layer4"):
        enc.load_backbone(tmp_path / "bad.pth")
    with pytest.raises(ValueError, match="r18.pth: not a torchvision resnet50"):
        ResNetEncoder("resnet50", 32, 8).load_backbone(tmp_path / "r18.pth")
    # the flow's training starts from the file; a small CNN refuses it
    from hoi.flow import FlowConfig, FlowData, TrainConfig, train_flow

    rng = np.random.default_rng(0)
    data = FlowData(
        x=rng.normal(size=(4, 9)).astype(np.float32),
        crops=rng.integers(0, 255, (4, 32, 32, 3), dtype=np.uint8),
        neighbours=np.zeros((4, 0), np.int64),
        distances=np.zeros((4, 0), np.float32),
    )
    mc = FlowConfig(dim=9, encoder="resnet18", depth=1, width=8, cond_dim=8, image_size=32)
    tc = TrainConfig(batch_size=2, max_steps=1, lr=1e-12, weight_decay=0.0, patience=None)
    res = train_flow(data, None, mc, tc, encoder_weights=tmp_path / "r18.pth")
    w = res.model.encoder.backbone.conv1.weight.detach()
    torch.testing.assert_close(w, sd["module.conv1.weight"], atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="pretrained weights need a ResNet image encoder"):
        train_flow(
            data, None, FlowConfig(dim=9, depth=1, width=8, cond_dim=8), tc, encoder_weights=tmp_path / "r18.pth"
        )
