"""The object pose model's pieces against independent references: the crop window against naive sampling and
projection, the twins against the symmetry's closed form, the outline clicks against the edge definition, the loss
against its formula written out as a loop, PnP on a perfect prediction, and the outline distance against brute
force."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hoi.geometry.camera import annotation_intrinsics
from hoi.objects import load_template, rotation_error_deg
from hoi.objects.symmetry import axis_angle_matrix
from hoi.objpose.crop import NUM_CHANNELS, CropWindow, frame_channels, object_window
from hoi.objpose.errors import outline_distance_px
from hoi.objpose.model import ObjectPoseNet, load_model, save_model
from hoi.objpose.outline import edge_pixels, outline_clicks
from hoi.objpose.predict import PredictSettings, _one_frame, pose_from_correspondences
from hoi.objpose.targets import (
    CoordinateFrame,
    canonical_about_axis,
    render_coordinates,
    twin_rotations,
    twin_targets,
)
from hoi.objpose.train import pose_loss
from hoi.tables.correspondence import decode_correspondence

W = H = 256
K = annotation_intrinsics(W, H, 55.0)


def test_crop_window_maps_points_both_ways_and_samples_like_a_naive_loop():
    win = CropWindow(100.3, 80.7, 51.0, 16)
    uv = np.random.default_rng(0).uniform(0, 16, (20, 2))
    np.testing.assert_allclose(win.to_crop(win.to_image(uv)), uv, atol=1e-9)
    img = np.random.default_rng(1).integers(0, 255, (H, W), dtype=np.uint8)
    got = win.warp(img, nearest=True)
    for i in range(16):
        for j in range(16):  # crop pixel centre (j + 0.5, i + 0.5) -> image point -> the pixel containing it
            u, v = win.to_image(np.array([j + 0.5, i + 0.5]))
            assert got[i, j] == img[int(math.floor(v)), int(math.floor(u))] or abs(u % 1 - 0.5) > 0.49


def test_crop_intrinsics_project_as_the_image_camera_then_the_window():
    win = object_window(np.array([90.0, 60.0, 130.0, 140.0]), 64)
    Kc = win.intrinsics(K)
    X = np.array([[0.1, -0.2, 3.0], [-0.3, 0.05, 4.0]])
    img_uv = X[:, :2] / X[:, 2:] * K[:2] + K[2:]
    crop_uv = X[:, :2] / X[:, 2:] * Kc[:2] + Kc[2:]
    np.testing.assert_allclose(win.to_crop(img_uv), crop_uv, atol=1e-9)


def test_object_window_rejects_bad_boxes():
    with pytest.raises(ValueError, match="object box"):
        object_window(np.array([10.0, 10.0, 5.0, 20.0]), 64)
    with pytest.raises(ValueError, match="object box"):
        object_window(np.array([np.nan, 0, 1, 1]), 64)


def test_frame_channels_shape_range_and_wrong_input():
    img = np.full((H, W, 3), 200, np.uint8)
    mask = np.zeros((H, W), bool)
    mask[100:120, 100:120] = True
    kp = np.array([[110.0, 110.0], [np.nan, np.nan]])
    win = object_window(np.array([100.0, 100, 120, 120]), 32)
    x = frame_channels(win, img, mask, mask, kp, np.array([1.0, 1.0]))
    assert x.shape == (NUM_CHANNELS, 32, 32) and x.dtype == np.float32
    assert 0 <= x.min() and x.max() <= 1 and x[3].max() == 1
    # the keypoint blob: a Gaussian of sigma 1.5 crop pixels at the keypoint's crop position, written out
    u, v = win.to_crop(kp[0])
    i, j = np.unravel_index(np.argmax(x[5]), x[5].shape)
    assert x[5, i, j] == pytest.approx(math.exp(-((j + 0.5 - u) ** 2 + (i + 0.5 - v) ** 2) / (2 * 1.5**2)), rel=1e-5)
    assert abs(j + 0.5 - u) <= 0.5 and abs(i + 0.5 - v) <= 0.5
    with pytest.raises(ValueError, match="uint8"):
        frame_channels(object_window(np.array([0.0, 0, 9, 9]), 8), img.astype(float), mask, mask, kp, np.ones(2))


@pytest.mark.parametrize("category", ["skateboard", "baseball_bat", "basketball", "cello"])
def test_twins_render_the_same_image_and_targets_follow_the_symmetry(category):
    tpl = load_template(category)
    R = Rotation.random(random_state=3).as_matrix()
    t = np.array([0.1, -0.1, 3.5])
    twins = twin_rotations(R, t, tpl.symmetry)
    frame = CoordinateFrame.of(tpl)
    seen, coords = render_coordinates(tpl, R, t, K, W, H)
    assert seen.sum() > 50
    for Rg in twins:
        if not tpl.symmetry.spherical:
            assert rotation_error_deg(Rg, R, tpl.symmetry) < 1e-3  # a twin is the same pose up to the symmetry
    y = twin_targets(coords[seen], R, twins, frame)
    for g, Rg in enumerate(twins):  # v' = R'^T R v, normalised, written out
        v = coords[seen]
        np.testing.assert_allclose(y[g], ((Rg.T @ R @ v.T).T - frame.centre) / frame.half, atol=1e-9)


def test_canonical_turn_about_the_axis_forgets_the_turn():
    axis = np.array([0.0, 1.0, 0.0])
    R = Rotation.random(random_state=5).as_matrix()
    t = np.array([0.2, 0.1, 3.0])
    base = canonical_about_axis(R, t, axis)
    for theta in (0.3, 1.7, -2.5):
        turned = R @ axis_angle_matrix(axis, theta)  # the same image for an axis-symmetric object
        np.testing.assert_allclose(canonical_about_axis(turned, t, axis), base, atol=1e-9)


def test_outline_clicks_lie_on_each_parts_edge_and_respect_the_budget():
    labels = -np.ones((60, 60), int)
    labels[10:30, 10:40] = 0
    labels[30:50, 20:30] = 1
    labels[5:7, 50:52] = 2  # 4 px: under min_part_px, not clicked
    c = outline_clicks(labels, 3, per_part=5, max_clicks=8, min_part_px=12)
    valid = c[:, 2] >= 0
    assert valid.sum() == 8 and set(c[valid, 2].astype(int)) == {0, 1}
    assert np.isnan(c[~valid, :2]).all()
    for u, v, p in c[valid]:
        assert edge_pixels(labels == int(p))[int(v), int(u)]
    assert (np.diff(c[valid, 2]) >= 0).all()  # sorted by part
    again = outline_clicks(labels, 3, per_part=5, max_clicks=8, min_part_px=12)
    np.testing.assert_array_equal(c, again)  # the model's proposal is deterministic


def test_pose_loss_matches_its_formula_written_as_a_loop():
    g = torch.Generator().manual_seed(0)
    B, G, S = 3, 2, 8
    out = torch.randn(B, 4, S, S, generator=g)
    twins = torch.randn(B, G, 3, S, S, generator=g)
    mask = (torch.rand(B, S, S, generator=g) > 0.5).float()
    mask[2] = 0  # a crop with no target: no coordinate term
    loss, best = pose_loss(out, twins, mask, mask_weight=0.7)
    per_frame, has = [], []
    for b in range(B):
        l1s = []
        for k in range(G):
            tot, n = 0.0, 0
            for i in range(S):
                for j in range(S):
                    if mask[b, i, j] > 0:
                        tot += sum(abs(float(out[b, c, i, j] - twins[b, k, c, i, j])) for c in range(3)) / 3
                        n += 1
            l1s.append(tot / max(n, 1))
        per_frame.append(min(l1s))
        has.append(bool(mask[b].sum() > 0))
    bce = 0.0
    for b in range(B):
        for i in range(S):
            for j in range(S):
                p = 1 / (1 + math.exp(-float(out[b, 3, i, j])))
                y = float(mask[b, i, j])
                bce -= y * math.log(p) + (1 - y) * math.log(1 - p)
    bce /= B * S * S
    coord = sum(f for f, h in zip(per_frame, has) if h) / sum(has)
    assert float(loss) == pytest.approx(coord + 0.7 * bce, rel=1e-5)
    np.testing.assert_allclose(best.numpy()[:2], per_frame[:2], rtol=1e-5)


def test_pose_loss_gradient_check():
    g = torch.Generator().manual_seed(1)
    out = torch.randn(2, 4, 4, 4, generator=g, dtype=torch.float64, requires_grad=True)
    twins = torch.randn(2, 2, 3, 4, 4, generator=g, dtype=torch.float64)
    mask = (torch.rand(2, 4, 4, generator=g) > 0.3).double()
    assert torch.autograd.gradcheck(lambda o: pose_loss(o, twins, mask, 1.0)[0], (out,))


@pytest.mark.parametrize("category", ["skateboard", "cello"])
def test_a_perfect_prediction_gives_the_pose_back(category):
    """The rendered target coordinates fed back as the model's output: PnP recovers the pose (the geometry of the
    crop, the targets and the PnP agree), the score is high and the clicks lie on the object."""
    tpl = load_template(category)
    frame = CoordinateFrame.of(tpl)
    for k in range(3):
        R = Rotation.random(random_state=10 + k).as_matrix()
        t = np.array([0.1 * k, -0.1, 3.0 + 0.5 * k])
        seen, coords = render_coordinates(tpl, R, t, K, W, H)
        rows, cols = np.nonzero(seen)
        win = object_window(np.array([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1], float), 64)
        target = twin_targets(coords, R, twin_rotations(R, t, tpl.symmetry), frame)[0].astype(np.float32)
        target[~seen] = 0
        y = np.zeros((4, 64, 64), np.float32)
        y[:3] = win.warp(target, nearest=True).transpose(2, 0, 1)
        y[3] = np.where(win.warp(seen.astype(np.uint8), nearest=True) > 0, 5.0, -5.0)
        p = _one_frame(
            tpl, frame, win, y, np.zeros((H, W, 3), np.uint8), seen, np.zeros((H, W), bool), K, PredictSettings()
        )
        assert rotation_error_deg(p.R, R, tpl.symmetry) < 2.0
        assert np.linalg.norm(p.t - t) < 0.05
        assert p.score > 0.7 and p.correspondence
        map_mask, map_xyz = decode_correspondence(p.correspondence)
        assert map_mask.sum() > 0.8 * seen.sum() and not (map_mask & ~seen).any()
        err = np.abs(map_xyz[map_mask] - coords[map_mask]).max(1)  # nearest crop pixel: within a crop pixel's reach
        assert np.median(err) < 1.5 * 2 * frame.half.max() / 64  # one crop pixel of the object, in metres
        clicks = p.clicks[p.clicks[:, 2] >= 0]
        assert len(clicks) >= 4 and seen[clicks[:, 1].astype(int), clicks[:, 0].astype(int)].all()


def test_pnp_refuses_too_few_points():
    assert pose_from_correspondences(np.zeros((5, 2)), np.zeros((5, 3)), K, PredictSettings()) is None


def test_model_shapes_wrong_input_and_save_load_round_trip(tmp_path):
    torch.manual_seed(0)
    net = ObjectPoseNet(8).eval()
    x = torch.rand(2, NUM_CHANNELS, 32, 32)
    assert net(x).shape == (2, 4, 32, 32)
    with pytest.raises(ValueError, match="multiple of 8"):
        net(torch.rand(1, NUM_CHANNELS, 30, 30))
    save_model(net, tmp_path / "m.pt", {"category": "cello"})
    back, meta = load_model(tmp_path / "m.pt")
    assert meta == {"category": "cello"}
    with torch.no_grad():
        torch.testing.assert_close(back(x), net(x))
    other = ObjectPoseNet(8)
    other.load_encoder(tmp_path / "m.pt")  # a user's weights file for the encoder
    torch.testing.assert_close(other.encoder[0][0].weight, net.encoder[0][0].weight)
    (tmp_path / "bad.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="bad.pt"):
        load_model(tmp_path / "bad.pt")
    torch.save({"model": {"head.weight": torch.zeros(1)}}, tmp_path / "noenc.pt")
    with pytest.raises(ValueError, match="no encoder weights"):
        other.load_encoder(tmp_path / "noenc.pt")


def test_outline_distance_against_brute_force():
    a = np.zeros((40, 40), bool)
    a[10:25, 8:20] = True
    b = np.zeros((40, 40), bool)
    b[13:30, 11:26] = True
    ea, eb = np.argwhere(edge_pixels(a)), np.argwhere(edge_pixels(b))
    d_ab = np.sqrt(((ea[:, None] - eb[None]) ** 2).sum(-1)).min(1).mean()
    d_ba = np.sqrt(((eb[:, None] - ea[None]) ** 2).sum(-1)).min(1).mean()
    assert outline_distance_px(a, b) == pytest.approx(0.5 * (d_ab + d_ba), abs=1e-3)
    assert outline_distance_px(a, a) == 0.0
    assert outline_distance_px(a, np.zeros_like(a)) == float("inf")
