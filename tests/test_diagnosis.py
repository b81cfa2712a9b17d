"""The prior diagnosis measures: the ambiguous ray, the true item's NLL and the landscape along the ray."""

import numpy as np
import pytest
import torch

from hoi.fit.diagnosis import along_ray, landscape_figure, prior_landscape, true_item_nll
from hoi.flow import FlowConfig, HOIFlow
from hoi.geometry import points_to_25d

DT = torch.float64


def _scene(B=3, n_body=4, n_obj=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    X = torch.randn(B, n_body + n_obj, 3, generator=g, dtype=DT) * 0.4
    C = torch.randn(B, 3, generator=g, dtype=DT)
    C = 3 * C / C.norm(dim=-1, keepdim=True)
    return X, C, n_body


def test_along_ray_keeps_the_image_and_moves_the_object_centre_by_the_offset():
    X, C, nb = _scene()
    off = torch.tensor([-0.5, -0.1, 0.0, 0.2, 0.5], dtype=DT)
    M = along_ray(X, nb, C, off)
    assert M.shape == (3, 5, 7, 3)
    for b in range(3):
        d0 = (X[b, nb:].mean(0) - C[b]).norm()
        rays0 = points_to_25d(X[b], C[b])[:-1]
        for o in range(5):
            assert torch.equal(M[b, o, :nb], X[b, :nb])  # the body stays
            # every keypoint stays on its ray from the test camera: the test image is unchanged
            torch.testing.assert_close(points_to_25d(M[b, o], C[b])[:-1], rays0, atol=1e-12, rtol=0)
            d = (M[b, o, nb:].mean(0) - C[b]).norm()
            assert abs(float(d - d0) - float(off[o])) < 1e-12  # the centre moved by the offset along the ray
    torch.testing.assert_close(M[:, 2], X)


@pytest.mark.slow
def test_true_item_nll_and_landscape_against_direct_evaluation(tmp_path):
    X, C, nb = _scene()
    flow = HOIFlow(FlowConfig(dim=3 * 8, depth=2, width=16, condition="none")).double().eval()
    nll = true_item_nll(flow, None, X, C)
    for b in range(3):
        item = torch.cat([(X[b, i] - C[b]) / (X[b, i] - C[b]).norm() for i in range(7)] + [C[b]])
        assert abs(float(nll[b]) + float(flow.log_prob(item[None])[0].detach())) < 1e-9
    off = np.array([-0.3, 0.0, 0.3])
    land = prior_landscape(flow, None, X, nb, C, off, virtual_cameras=4, seed=1)
    assert land.shape == (3, 3) and np.isfinite(land).all()
    # with fixed cameras: -log p / D of the moved layouts seen from the cameras the flow samples (same seed)
    cams = flow.sample(4, generator=torch.Generator().manual_seed(1))[0, :, -3:].detach()
    moved = along_ray(X, nb, C, torch.as_tensor(off))
    for b in range(3):
        for o in range(3):
            lp = [
                float(flow.log_prob(points_to_25d(moved[b, o], cams[j]).reshape(1, -1))[0].detach()) for j in range(4)
            ]
            assert abs(land[b, o] + np.mean(lp) / 24) < 1e-9
    # optimised cameras can only lower the prior at every offset
    opt = prior_landscape(flow, None, X, nb, C, off, virtual_cameras=4, seed=1, camera_steps=20, lr=0.01)
    assert (opt <= land + 1e-9).all() and (opt < land).any()
    landscape_figure(off, {("f", "fixed"): land, ("f", "optimised"): opt, ("g", "fixed"): land}, tmp_path / "l.png")
    assert (tmp_path / "l.png").stat().st_size > 0
    with pytest.raises(ValueError, match="reduction"):
        prior_landscape(flow, None, X, nb, C, off, reduction="mean")


# ------------------------------------------------------------------------------------------------ reference rungs
def test_landscape_share_counts_minima_within_ten_centimetres():
    from hoi.fit.references import landscape_share

    off = np.array([-0.3, -0.2, -0.1, 0.0, 0.1, 0.2])
    curves = np.array([[5, 4, 3, 2, 3, 4], [5, 4, 3, 2, 1.5, 4], [0, 1, 2, 3, 4, 5], [9, 9, 1, 9, 9, 9.0]])
    got = landscape_share(curves, off)
    # minima at 0, +10, -30, -10 cm: three of four within 10 cm (inclusive), median |argmin| 10 cm
    assert got == {"share_min_within_10cm": 0.75, "median_abs_min_offset_cm": 10.0, "frames": 4}


def test_the_in_sample_flow_prefers_each_frames_own_layout():
    """Trained on two frames' true layouts (no condition), the in-sample flow gives each frame's own views a
    higher density than the same views with the object moved 30 cm along the camera ray."""
    from hoi.fit.references import insample_flow

    X, C, nb = _scene(B=2, n_body=22, n_obj=2, seed=3)
    X, C = X.numpy(), C.numpy()
    items = points_to_25d(torch.as_tensor(X), torch.as_tensor(C)).numpy()
    rng = np.random.default_rng(0)
    cams = rng.normal(size=(64, 3))
    cams = 3 * cams / np.linalg.norm(cams, axis=-1, keepdims=True)
    settings = dict(condition="none", depth=2, width=64, batch_size=2, epochs=1000, max_steps=400, lr=1e-3, noise=0.04)
    flow, summary = insample_flow(settings, items, X, None, cams, seed=0)
    assert summary["steps"] == 400 and np.isfinite(summary["train_nll_last"])
    moved = along_ray(torch.as_tensor(X), 22, torch.as_tensor(C), torch.tensor([0.0, 0.3], dtype=DT))
    with torch.no_grad():
        flow = flow.double()
        for b in range(2):
            v = torch.as_tensor(cams[:16], dtype=DT)
            lp = [flow.log_prob(points_to_25d(moved[b, o][None].expand(16, -1, -1), v).reshape(16, -1)) for o in (0, 1)]
            assert float(lp[0].mean()) > float(lp[1].mean()) + 1.0
    # trained on one frame (twice), its landscape (cameras drawn from it, as the fit draws them) in its own convention
    # (the truth) has its minimum at the true depth
    from hoi.fit.references import split_landscape

    one, _ = insample_flow(settings, items[[0, 0]], X[[0, 0]], None, cams, seed=0)
    offsets = np.array([-0.3, -0.15, 0.0, 0.15, 0.3])
    rec = split_landscape(one.double(), None, X[:1], C[:1], np.ones(1, bool), offsets, {"virtual_cameras": 64})
    for tag in ("fixed", "optimised"):
        assert rec[tag] == {"share_min_within_10cm": 1.0, "median_abs_min_offset_cm": 0.0, "frames": 1}
    assert split_landscape(one, None, X[:0], C[:0], np.zeros(2, bool), offsets, {})["frames"] == 0
    with pytest.raises(ValueError, match="in-sample flow"):
        insample_flow({**settings, "condition": "keypoints"}, items, X, None, cams)


def test_references_markdown_lists_every_rung_and_the_mean():
    from hoi.metrics.summary import references_markdown

    def rec(cat, k):
        land = {s: {t: {"share_min_within_10cm": k / 10} for t in ("fixed", "optimised")} for s in ("train", "test")}
        return {
            "category": cat,
            "perfect_density": {"sigma": 0.04, "prior": k, "ours": k + 1},
            "insample_flow": {"prior": 2 * k, "ours": 2 * k + 1},
            "landscape": land,
        }

    empty = rec("basketball", 2.0)
    empty["landscape"]["test"] = {"frames": 0, "why": "no frame with an annotated layout (none kept)"}
    lines = references_markdown([rec("violin", 3.0), rec("cello", 1.0), empty])
    # the mean over the categories that have it
    assert "| test, annotated layout, cameras fixed | – | 0.10 | 0.30 | 0.20 |" in lines
    text = "\n".join(references_markdown([rec("violin", 3.0), rec("cello", 1.0)]))
    assert "| rung | cello | violin | mean |" in text
    assert "| perfect density, prior | 1.00 | 3.00 | 2.00 |" in text
    assert "| in-sample flow, ours | 3.00 | 7.00 | 5.00 |" in text
    assert "| train, annotated layout, cameras optimised | 0.10 | 0.30 | 0.20 |" in text and "sigma 0.04" in text
    assert "in-sample flow on its own frames" not in text  # records without its landscape: no row
    assert "true layout, cameras" not in text  # records without the true-layout landscapes: no row
    withland = [rec("violin", 3.0), rec("cello", 1.0)]
    for r, v in zip(withland, (0.9, 0.5)):
        r["insample_flow"]["landscape"] = {t: {"share_min_within_10cm": v} for t in ("fixed", "optimised")}
    withland[0]["landscape"]["train_truth"] = {t: {"share_min_within_10cm": 0.8} for t in ("fixed", "optimised")}
    text = "\n".join(references_markdown(withland))
    assert "| in-sample flow on its own frames (true layout), cameras fixed | 0.50 | 0.90 | 0.70 |" in text
    assert "| train, true layout, cameras fixed | – | 0.80 | 0.80 |" in text  # only violin has it
