"""The click protocol (hoi.objpose.protocol): the paper's keypoint clicks, their visibility, and the solver on them."""

import numpy as np
import pytest

from hoi.objects import load_template, rotation_error_deg
from hoi.objpose.clicks import click_residuals, solve_object_pose
from hoi.objpose.protocol import (
    ClickProtocol,
    annotation_keypoint_vertices,
    annotation_keypoints,
    keypoint_clicks,
    pose_keypoint_clicks,
    visible_keypoints,
)
from hoi.render import rasterize
from hoi.synth.clicks import simulate_clicks

K = np.array([600.0, 600.0, 320.0, 240.0])
W, H = 640, 480


def _pose(template, seed):
    """A random camera-frame pose that puts the object in view, 3 sizes away."""
    from scipy.spatial.transform import Rotation

    R = Rotation.random(random_state=seed).as_matrix()
    t = np.array([0.05, -0.03, 3.0 * template.typical_size + 0.5])
    return R, t


def _depth(template, R, t, scale=1.0, extra=()):
    V = scale * np.asarray(template.vertices) @ R.T + t
    return rasterize([(V, template.faces), *extra], *K, W, H)


@pytest.mark.parametrize("category", ["skateboard", "cello", "tennis_racket"])
def test_keypoints_are_farthest_point_samples_of_each_part(category):
    tpl = load_template(category)
    index, part = annotation_keypoint_vertices(tpl, 5)
    V, vp = np.asarray(tpl.vertices), np.asarray(tpl.vertex_part)
    assert np.array_equal(vp[index], part)
    for p in range(len(tpl.part_names)):
        ids = np.flatnonzero(vp == p)
        got = index[part == p]
        assert len(got) == min(5, len(np.unique(V[ids], axis=0)))
        # a naive loop: the first is the part's vertex farthest from its centroid, each next the farthest from the
        # chosen ones
        P = V[ids]
        want = [ids[int(np.argmax([np.linalg.norm(x - P.mean(0)) for x in P]))]]
        while len(want) < len(got):
            d = [min(np.linalg.norm(V[i] - V[j]) for j in want) for i in ids]
            want.append(ids[int(np.argmax(d))])
        assert got.tolist() == want
    pts, lab = annotation_keypoints(tpl, 5)
    assert np.array_equal(pts, V[index]) and np.array_equal(lab, part)


def test_visibility_is_read_from_the_depth_the_clicker_sees():
    pts = np.array([[0.0, 0.0, 2.0], [0.5, 0.0, 2.0], [0.0, 0.0, -1.0], [10.0, 0.0, 2.0]])
    depth = np.full((H, W), np.inf, np.float32)
    uv, vis = visible_keypoints(pts, K, depth, 0.01)
    assert np.allclose(uv[0], [320.0, 240.0]) and np.allclose(uv[1], [470.0, 240.0])
    assert vis.tolist() == [True, True, False, False]  # behind the camera; outside the image
    depth[200:280, 300:340] = 1.5  # an occluder in front of the first point only
    assert visible_keypoints(pts, K, depth, 0.01)[1].tolist() == [False, True, False, False]
    depth[200:280, 300:340] = 1.995  # a surface within the tolerance: the point's own rim
    assert visible_keypoints(pts, K, depth, 0.01)[1].tolist() == [True, True, False, False]


def test_clicks_take_every_visible_part_before_a_second_keypoint_of_any():
    parts = np.array([0, 0, 0, 1, 1, 2])
    pts = np.stack([np.linspace(-0.3, 0.3, 6), np.zeros(6), np.full(6, 2.0)], 1)
    depth = np.full((H, W), np.inf)
    out = keypoint_clicks(pts, parts, K, depth, 0.01, 4)
    got = [(int(p), u) for u, v, p in out if p >= 0]
    # round-robin: the first keypoint of each of the 3 parts, then the second of the part with most visible
    assert [p for p, _ in got] == [0, 0, 1, 2]
    assert np.allclose([u for _, u in got], K[0] * pts[[0, 1, 3, 5], 0] / 2.0 + K[2])
    assert np.isnan(keypoint_clicks(pts, parts, K, np.zeros((H, W)), 0.01, 4)[:, 0]).all()  # all hidden: none


def test_the_world_annotator_does_not_click_what_the_person_covers():
    tpl = load_template("skateboard")
    R, t = _pose(tpl, 3)
    proto = ClickProtocol("keypoints", 6, max_clicks=64)  # room for every keypoint: the sets compare exactly
    V = np.asarray(tpl.vertices) @ R.T + t
    frag = rasterize([(V, tpl.faces)], *K, W, H)
    rng = np.random.default_rng(0)
    alone = simulate_clicks(proto, frag, 0, tpl, V, 1.0, K, rng, noise_px=0.0)
    assert np.allclose(alone, pose_keypoint_clicks(tpl, R, t, 1.0, K, frag.depth, proto), equal_nan=True)
    alone = alone[alone[:, 2] >= 0]
    left = alone[:, 0] < K[2]
    assert left.sum() >= 2 and (~left).sum() >= 2
    # a wall at 1 m (the object is at ~3 m) over the left half of the image, u < cx, rendered as mesh 0
    wall = np.array([[-5.0, -5.0, 1.0], [0.0, -5.0, 1.0], [0.0, 5.0, 1.0], [-5.0, 5.0, 1.0]])
    frag2 = rasterize([(wall, np.array([[0, 1, 2], [0, 2, 3]])), (V, tpl.faces)], *K, W, H)
    covered = simulate_clicks(proto, frag2, 1, tpl, V, 1.0, K, rng, noise_px=0.0)
    covered = covered[covered[:, 2] >= 0]
    assert np.allclose(covered, alone[~left])


@pytest.mark.parametrize("category", ["skateboard", "cello"])
def test_residual_is_the_papers_objective_over_the_part_keypoints(category):
    tpl = load_template(category)
    proto = ClickProtocol("keypoints", 6)
    R, t = _pose(tpl, 5)
    rng = np.random.default_rng(1)
    clicks = pose_keypoint_clicks(tpl, R, t, 1.0, K, _depth(tpl, R, t).depth, proto, rng, noise_px=2.0)
    pts, lab = annotation_keypoints(tpl, 6)
    got = click_residuals(clicks, tpl, K, R, t, protocol=proto)
    for m, (u, v, p) in enumerate(clicks):  # naive: min over the part's keypoints of the projection distance
        if p < 0:
            assert np.isnan(got[m])
            continue
        X = pts[lab == int(p)] @ R.T + t
        d = [np.hypot(K[0] * x / z + K[2] - u, K[1] * y / z + K[3] - v) for x, y, z in X]
        assert got[m] == pytest.approx(min(d), abs=1e-9)


@pytest.mark.parametrize("category", ["skateboard", "cello", "tennis_racket"])
def test_noiseless_keypoint_clicks_give_the_pose_back_from_no_start(category):
    tpl = load_template(category)
    proto = ClickProtocol("keypoints", 6)
    errs = []
    for seed in range(4):
        R, t = _pose(tpl, 10 + seed)
        clicks = pose_keypoint_clicks(tpl, R, t, 1.0, K, _depth(tpl, R, t).depth, proto)
        assert (clicks[:, 2] >= 0).sum() >= 6
        fit = solve_object_pose(clicks, tpl, K, None, None, 1.0, protocol=proto, image_size=(W, H))
        assert np.nanmax(click_residuals(clicks, tpl, K, fit.R, fit.t, protocol=proto)) < 0.5
        errs.append(rotation_error_deg(fit.R, R, tpl.symmetry))
        assert np.linalg.norm(fit.t - t) < 0.05 * np.linalg.norm(t) or errs[-1] > 5
    assert np.median(errs) < 2.0, errs


def test_protocol_settings_are_checked():
    assert ClickProtocol.from_settings({"protocol": "keypoints", "per_part": 3}) == ClickProtocol("keypoints", 3)
    assert ClickProtocol.from_settings(None).kind == "outline"
    assert ClickProtocol("outline").refine == "contour" and ClickProtocol().refine == "none"
    with pytest.raises(ValueError, match="one of"):
        ClickProtocol("corners")
    with pytest.raises(ValueError, match="per_part"):
        ClickProtocol("keypoints", 0)
    with pytest.raises(ValueError, match="unknown keys"):
        ClickProtocol.from_settings({"protocol": "keypoints", "perpart": 3})


def test_a_ball_is_clicked_on_its_outline_in_either_protocol():
    ball, board = load_template("basketball"), load_template("skateboard")
    assert ClickProtocol("keypoints", 6).for_template(ball) == ClickProtocol("outline", 6)
    assert ClickProtocol("keypoints", 6).for_template(board) == ClickProtocol("keypoints", 6)
    R, t = _pose(ball, 0)
    V = np.asarray(ball.vertices) @ R.T + t
    frag = rasterize([(V, ball.faces)], *K, W, H)
    got = simulate_clicks(ClickProtocol("keypoints", 6), frag, 0, ball, V, 1.0, K, np.random.default_rng(0), 0.0)
    want = simulate_clicks(ClickProtocol("outline", 6), frag, 0, ball, V, 1.0, K, np.random.default_rng(0), 0.0)
    assert np.array_equal(got, want, equal_nan=True) and (got[:, 2] >= 0).sum() == 6


def test_the_keypoint_sheet_shows_each_parts_colour(tmp_path):
    from hoi.objpose.protocol import main

    out = tmp_path / "skateboard.png"
    main(["--category", "skateboard", "--out", str(out)])
    import cv2

    img = cv2.imread(str(out))
    assert img.shape == (360, 1080, 3)
    assert (img < 250).any(axis=2).mean() > 0.02  # something is drawn on the white sheet


def test_the_loop_leaves_a_frame_with_too_few_clicks_unsolved():
    from hoi.loop.stage import solve_clicks

    tpl = load_template("cello")
    proto = ClickProtocol("keypoints", 6)
    R, t = _pose(tpl, 21)
    full = pose_keypoint_clicks(tpl, R, t, 1.0, K, _depth(tpl, R, t).depth, proto)
    few = full.copy()
    few[3:] = [np.nan, np.nan, -1.0]  # a person saw 3 keypoints: fewer than min_clicks
    clicks = np.stack([full, few])
    nan_R, nan_t = np.full((2, 3, 3), np.nan), np.full((2, 3), np.nan)
    solver = {"iters": 100, "n_restarts": 3, "min_clicks": 4}
    got_R, got_t, res = solve_clicks(tpl, clicks, np.tile(K, (2, 1)), nan_R, nan_t, solver, (W, H), proto)
    assert rotation_error_deg(got_R[0], R, tpl.symmetry) < 2.0 and np.isfinite(res[0])
    assert np.isnan(got_R[1]).all() and np.isnan(got_t[1]).all() and np.isnan(res[1])


def test_the_sheet_draws_each_part_in_its_label_studio_colour():
    from hoi.objpose.protocol import PART_COLOURS, keypoint_sheet
    from hoi.review.tasks import label_config

    tpl = load_template("skateboard")
    xml = label_config(tpl.part_names)
    sheet = keypoint_sheet(tpl, 6)
    for p, name in enumerate(tpl.part_names):
        colour = PART_COLOURS[p % len(PART_COLOURS)]
        assert f'value="{name}" background="{colour}"' in xml
        rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(sheet.astype(int) - rgb).max(axis=2) == 0).any(), (
            name
        )  # the part's dots and name are drawn in it
