"""The in-the-wild world's properties, each against a closed form or a count: the camera path (the person's turn,
zoom, a static camera when off), the object's size among the category's products, balanced archetypes, the grip's
offset, a pose detector's left/right inversions, and the two worlds' configs."""

import math

import numpy as np
import pytest

from hoi.config import load_config_file, world_settings
from hoi.synth import load_archetypes, synthetic_videos
from hoi.synth.detectors import invert_keypoints, left_right_swap
from hoi.synth.world import CameraPath, assign_archetypes, plan_video, video_cameras

SCHEMA = "workflow/schemas/config.schema.yaml"


def _config(*overlays):
    return load_config_file("config/config.yaml", SCHEMA, overlays)


def _centre_azimuths(cams, centre):
    """The camera centres' azimuths about the vertical axis through ``centre`` (degrees)."""
    out = []
    for R, T, _ in cams:
        c = -R.T @ T - centre
        out.append(math.degrees(math.atan2(c[0], c[2])))
    return np.array(out)


def _plan(anny_body, settings, video="v000", category="cello"):
    return plan_video(category, video, "train", settings, 3, anny_body, load_archetypes(category))


def test_the_camera_turns_and_zooms_as_planned_and_stays_put_without_a_path(anny_body):
    """Without a path every frame has the first frame's camera; with one, the camera centre's azimuth about the
    framing centre moves linearly by the planned turn, its elevation by the planned change, the focal length by
    the planned zoom of the framing margin, and the camera keeps looking at the centre."""
    s = world_settings(_config(), "cello")
    s["camera"]["path"] = {"turn_deg": 0, "elevation_deg": 0, "zoom": 0, "shake_deg": 0}
    plan = _plan(anny_body, s)
    assert plan.path is None
    pts = np.random.default_rng(0).normal(size=(200, 3))
    static = video_cameras(plan, pts, 256, 256, np.random.default_rng(0))
    for R, T, K in static[1:]:
        np.testing.assert_array_equal(R, static[0][0])
        np.testing.assert_array_equal(T, static[0][1])
        np.testing.assert_array_equal(K, static[0][2])

    plan.path = CameraPath(turn_rad=math.radians(40), elevation_rad=math.radians(6), zoom=0.5)
    plan.distance_scale = 1.4
    cams = video_cameras(plan, pts, 256, 256, np.random.default_rng(0))
    centre = 0.5 * (pts.min(0) + pts.max(0))
    az = _centre_azimuths(cams, centre)
    T = plan.n_frames
    want = math.degrees(plan.azimuth) + 40 * np.arange(T) / (T - 1)
    np.testing.assert_allclose(np.unwrap(np.radians(az)), np.unwrap(np.radians(want)), atol=1e-9)
    el = [math.degrees(math.asin((-R.T @ Tc - centre)[1] / np.linalg.norm(-R.T @ Tc - centre))) for R, Tc, _ in cams]
    np.testing.assert_allclose(np.diff(el), 6 / (T - 1), atol=1e-9)
    f = np.array([K[0] for _, _, K in cams])
    np.testing.assert_allclose(f[-1] / f[0], 1 + 0.5 * 0.4, rtol=1e-12)
    for R, Tc, _ in cams:  # the optical axis (+z of the camera, in the body frame) points at the centre
        c = -R.T @ Tc
        axis = R.T @ np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(axis, (centre - c) / np.linalg.norm(centre - c), atol=1e-9)
    # a negative zoom starts zoomed in and ends at the framing focal length
    plan.path = CameraPath(zoom=-0.5)
    f = np.array([K[0] for _, _, K in video_cameras(plan, pts, 256, 256, np.random.default_rng(0))])
    np.testing.assert_allclose([f[0] / f[-1], f[-1]], [1.2, static[0][2][0]], rtol=1e-12)


def test_the_object_size_is_drawn_among_the_products_at_their_weights(anny_body):
    """Sizes come only from the category's list, at about their weights; without a list, 1 +- the jitter."""
    s = world_settings(_config(), "violin")
    sizes = s["object_size"]
    rel, w = np.array(sizes["relative"]), np.array(sizes["weights"], float)
    drawn = np.array([_plan(anny_body, s, f"v{i:03d}", "violin").scale for i in range(300)])
    assert set(np.round(drawn, 6)) <= set(np.round(rel, 6))
    share = np.array([np.mean(np.isclose(drawn, r)) for r in rel])
    np.testing.assert_allclose(share, w / w.sum(), atol=0.08)
    s["object_size"] = None
    jitter = s["archetype_jitter"]["scale"]
    free = np.array([_plan(anny_body, s, f"v{i:03d}", "violin").scale for i in range(50)])
    assert (np.abs(free - 1) <= jitter).all() and len(set(free)) == 50
    s["object_size"] = {"relative": [1.0, 0.9], "weights": [1.0]}
    with pytest.raises(ValueError, match="2 sizes but 1 weights"):
        _plan(anny_body, s)


def test_balanced_archetypes_put_every_test_archetype_in_training():
    """Each archetype gets at least floor(n_train / A) train videos; every test video's archetype has some."""
    for category in ("barbell", "cello", "tennis_racket"):
        arch = load_archetypes(category)
        for seed in range(5):
            split = synthetic_videos({"train": 8, "test": 2}, seed, category)
            got = assign_archetypes(split, arch, seed, category)
            assert set(got) == set(split)
            train = [got[v].name for v, sp in split.items() if sp == "train"]
            counts = {a.name: train.count(a.name) for a in arch}
            assert min(counts.values()) >= 8 // len(arch)
            assert all(got[v].name in train for v, sp in split.items() if sp == "test")
            assert got == assign_archetypes(split, arch, seed, category)  # seeded


def test_the_grip_offset_moves_the_hand_target_in_the_object_frame(anny_body):
    """With an offset, the IK's hand target is the exact handle point moved by ``R_rel @ offset``: the solved
    hand (the wrist plus 8 cm along the forearm, the IK's end point) lands on the moved point."""
    from scipy.spatial.transform import Rotation

    from hoi.objects import load_template
    from hoi.synth.ik import IDX, forward_kinematics

    arch = load_archetypes("cello")[1]  # standing_hold: the left hand on the neck
    template = load_template("cello")
    rest = anny_body.j_template_rest.double().numpy()
    R, t = arch.object_pose_at(0.0, 0.0, template, 1.0)
    off = {"l_wrist": np.array([0.0, 0.05, 0.02])}

    def hand(pose):
        _, P = forward_kinematics(rest, np.concatenate([np.eye(3)[None], Rotation.from_rotvec(pose).as_matrix()]))
        fore = P[IDX["l_wrist"]] - P[IDX["l_elbow"]]
        return P[IDX["l_wrist"]] + 0.08 * fore / np.linalg.norm(fore)

    exact = hand(arch.body_pose_at(0.0, 0.0, rest, R, t, 1.0, template))
    moved = hand(arch.body_pose_at(0.0, 0.0, rest, R, t, 1.0, template, grip_offsets=off))
    point = R @ arch.object_point(template, arch.reach["l_wrist"].point) + t
    np.testing.assert_allclose(exact, point, atol=1e-6)
    np.testing.assert_allclose(moved, point + R @ off["l_wrist"], atol=1e-6)


def test_keypoint_inversions_swap_left_and_right_pairs_at_their_rate():
    """Rate 1 swaps every left/right pair (the mirror twin's index, twice the identity), rate 0 nothing, and a
    rate p swaps about p of the pairs."""
    idx = left_right_swap()
    np.testing.assert_array_equal(idx[idx], np.arange(22))
    assert (idx != np.arange(22)).sum() == 16  # 8 pairs: hips, knees, ankles, feet, collars, shoulders, elbows, wrists
    kp, conf = np.random.default_rng(0).normal(size=(22, 2)), np.linspace(0, 1, 22)
    a, c = invert_keypoints(kp, conf, np.random.default_rng(1), 1.0)
    np.testing.assert_array_equal(a, kp[idx])
    np.testing.assert_array_equal(c, conf[idx])
    a, _ = invert_keypoints(kp, conf, np.random.default_rng(1), 0.0)
    assert a is kp
    r = np.random.default_rng(2)
    swapped = [np.sum(invert_keypoints(kp, conf, r, 0.3)[0][:, 0] != kp[:, 0]) / 2 for _ in range(400)]
    assert abs(np.mean(swapped) / 8 - 0.3) < 0.03


def test_the_default_world_is_the_wild_one_and_world_static_the_previous():
    """config.yaml's world has every in-the-wild property on, each category a size list whose weights match and
    whose most common size is the template's;
    config/world_static.yaml over it turns every one off again."""
    wild = _config()
    d = wild["world"]["defaults"]
    assert d["action_phase"] == "sampled" and d["archetypes"] == "balanced" and d["grip_offset_m"] > 0
    assert all(d["camera"]["path"][k] > 0 for k in ("turn_deg", "elevation_deg", "zoom", "shake_deg"))
    assert d["detector"]["keypoint_inversion"] > 0
    for c in wild["categories"]:
        sz = world_settings(wild, c)["object_size"]
        assert len(sz["relative"]) == len(sz["weights"])
        # the most common product is the template's size (the typical size the fit's scale starts from)
        assert abs(sz["relative"][int(np.argmax(sz["weights"]))] - 1.0) <= 0.02
    # many videos of few frames; the few-videos world spreads the same number of frames over a quarter of the videos
    few = _config("config/world_few_videos.yaml")["world"]["defaults"]
    assert d["videos"] == {"train": 32, "test": 8} and few["videos"] == {"train": 8, "test": 2}
    assert all((w["videos"]["train"] + w["videos"]["test"]) * w["fps"] * w["duration_s"] == 120 for w in (d, few))
    static = _config("config/world_static.yaml")
    assert static["world"]["defaults"]["videos"] == {"train": 8, "test": 2}
    for c in static["categories"]:
        s = world_settings(static, c)
        assert s["object_size"] is None and s["grip_offset_m"] == 0 and s["action_phase"] == "continuous"
        assert s["archetypes"] == "drawn" and s["detector"]["keypoint_inversion"] == 0
        assert not any(s["camera"]["path"].values()) and (s["fps"], s["duration_s"]) == (6, 4.0)
        assert s["object_colours"] == "per_category"
    assert all(world_settings(wild, c)["object_colours"] == "per_video" for c in wild["categories"])


def test_each_video_draws_its_own_object_colours_and_per_category_keeps_one_palette():
    """per_video: two videos of a category differ in every part's colour; per_category: a part's colour is the
    category's palette (``rng(seed, "part-colour", category, part)``, written out) times the video's tint."""
    from types import SimpleNamespace

    from hoi.objects import load_template
    from hoi.seeding import rng
    from hoi.synth.world import object_vertex_colors

    tpl = load_template("skateboard")
    a = SimpleNamespace(video="v000", colors={"object_tint": np.ones(3)})
    b = SimpleNamespace(video="v001", colors={"object_tint": np.ones(3)})
    ca, cb = (object_vertex_colors(tpl, p, 0, per_video=True) for p in (a, b))
    for part in range(len(tpl.part_names)):
        on = tpl.vertex_part == part
        assert not np.allclose(ca[on][0], cb[on][0])
    tint = np.array([0.9, 1.1, 1.0])
    old = object_vertex_colors(tpl, SimpleNamespace(video="v007", colors={"object_tint": tint}), 0, per_video=False)
    palette = np.array([rng(0, "part-colour", "skateboard", p).uniform(0.1, 0.9, 3) for p in tpl.part_names])
    np.testing.assert_allclose(old, np.clip(palette[tpl.vertex_part] * tint, 0, 1))
