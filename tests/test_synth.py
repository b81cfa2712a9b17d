import copy

import numpy as np
import pytest
import torch

from hoi.config import load_config_file, world_settings
from hoi.io import read_table
from hoi.objects import load_template
from hoi.render import rasterize
from hoi.synth import ArchetypeError, load_archetypes, synthetic_videos
from hoi.synth.archetypes import parse_archetypes
from hoi.synth.detectors import decode_correspondence
from hoi.synth.ik import IDX, forward_kinematics, solve_limbs
from hoi.synth.world import DET_SCHEMA, GT_SCHEMA, render_category

SCHEMA = "workflow/schemas/config.schema.yaml"


@pytest.fixture(scope="module")
def tiny_settings():
    cfg = load_config_file("config/test.yaml", SCHEMA)
    s = world_settings(cfg, "basketball")
    s["videos"] = {"train": 3, "test": 1}
    s["duration_s"] = 1.0
    s["away_fraction"] = 0.5
    return s


@pytest.fixture(scope="module")
def tiny_world(tmp_path_factory, anny_body, tiny_settings):
    out = tmp_path_factory.mktemp("world")
    summary = render_category(
        "basketball",
        tiny_settings,
        7,
        anny_body,
        out / "videos",
        out / "gt.parquet",
        out / "det.parquet",
        out / "split.json",
    )
    return out, summary


def test_split_is_four_to_one_by_video_and_stable():
    s = synthetic_videos({"train": 16, "test": 4}, 0, "cello")
    assert len(s) == 20 and sum(v == "test" for v in s.values()) == 4
    assert s == synthetic_videos({"train": 16, "test": 4}, 0, "cello")
    assert s != synthetic_videos({"train": 16, "test": 4}, 0, "violin")  # independent per category
    with pytest.raises(ValueError, match="at least one"):
        synthetic_videos({"train": 3, "test": 0}, 0, "cello")


def test_world_is_reproducible_from_the_seed(tmp_path, tiny_world, anny_body, tiny_settings):
    out, _ = tiny_world
    again = tmp_path / "again"
    render_category(
        "basketball",
        tiny_settings,
        7,
        anny_body,
        again / "videos",
        again / "gt.parquet",
        again / "det.parquet",
        again / "split.json",
    )
    a, _ = read_table(out / "gt.parquet", GT_SCHEMA)
    b, _ = read_table(again / "gt.parquet", GT_SCHEMA)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
    other = tmp_path / "other"
    render_category(
        "basketball",
        tiny_settings,
        8,
        anny_body,
        other / "videos",
        other / "gt.parquet",
        other / "det.parquet",
        other / "split.json",
    )
    c, _ = read_table(other / "gt.parquet", GT_SCHEMA)
    assert not np.array_equal(a["cam_R"], c["cam_R"])


def test_ground_truth_keypoints_project_onto_the_rendered_silhouettes(tiny_world, anny_body):
    out, summary = tiny_world
    gt, meta = read_table(out / "gt.parquet", GT_SCHEMA)
    tpl = load_template("basketball")
    n = len(gt["frame_id"])
    assert summary["frames"] == n and 0 < summary["interacting_fraction"] < 1  # some frames put the ball aside
    hits, total = 0, 0
    for i in range(0, n, 2):
        with torch.no_grad():
            body = anny_body(
                torch.as_tensor(np.array(gt["betas"][i][None]), dtype=torch.float32),
                torch.as_tensor(np.array(gt["body_pose"][i][None]), dtype=torch.float32),
            )
        R, T, K = gt["cam_R"][i], gt["cam_T"][i], gt["K"][i]
        vb = body.vertices[0].double().numpy() @ R.T + T
        vo = (gt["obj_scale"][i] * tpl.vertices @ gt["obj_R"][i].T + gt["obj_t"][i]) @ R.T + T
        frag = rasterize(
            [(vb, anny_body.faces.numpy()), (vo, tpl.faces)], *K, int(gt["width"][i]), int(gt["height"][i])
        )
        # the stored 3D joints are the posed body's joints; the stored 2D keypoints are their projections
        np.testing.assert_allclose(gt["joints_3d"][i], body.joints[0].double().numpy(), atol=1e-4)
        uv = gt["kps_2d"][i]
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < frag.width) & (uv[:, 1] >= 0) & (uv[:, 1] < frag.height)
        px = uv[inside].astype(int)
        hits += int(frag.covered[px[:, 1], px[:, 0]].sum())
        total += int(inside.sum())
    assert total > 0 and hits / total > 0.97


def test_detections_are_noisy_versions_of_the_truth(tiny_world):
    out, _ = tiny_world
    gt, _ = read_table(out / "gt.parquet", GT_SCHEMA)
    det, _ = read_table(out / "det.parquet", DET_SCHEMA)
    err = np.linalg.norm(det["keypoints"] - gt["kps_2d"][:, :22], axis=-1)
    conf = det["keypoint_conf"]
    assert 1.0 < np.median(err[conf > 0.7]) < 8.0
    assert np.all((conf >= 0) & (conf <= 1)) and (conf == 0).any()
    # the body estimate's depth is off (assumed focal length) but its rotation is close
    depth_ratio = det["est_cam_T"][:, 2] / gt["cam_T"][:, 2]
    assert np.median(depth_ratio) > 5
    test_rows = [i for i, s in enumerate(gt["split"]) if s == "test"]
    assert all(len(det["correspondence"][i]) > 0 for i in test_rows)
    assert all(len(det["correspondence"][i]) == 0 for i in range(len(gt["split"])) if gt["split"][i] == "train")
    i = max(test_rows, key=lambda i: gt["visible_object_px"][i])
    assert gt["visible_object_px"][i] > 10
    mask, coords = decode_correspondence(det["correspondence"][i])
    r = np.linalg.norm(coords[mask], axis=1)  # basketball: template coordinates lie on the 12 cm sphere
    assert mask.sum() == gt["visible_object_px"][i] and np.allclose(r, 0.12, atol=0.01)


def test_limb_ik_reaches_targets(anny_body):
    rest = anny_body.j_template_rest.double().numpy()
    targets = {"l_wrist": np.array([0.3, 0.1, 0.35]), "r_ankle": np.array([-0.2, -0.6, 0.3])}
    pose = solve_limbs(rest, np.zeros((21, 3)), targets)
    from scipy.spatial.transform import Rotation

    G, P = forward_kinematics(rest, np.concatenate([np.eye(3)[None], Rotation.from_rotvec(pose).as_matrix()]))
    hand = P[IDX["l_wrist"]] + 0.08 * (P[IDX["l_wrist"]] - P[IDX["l_elbow"]]) / np.linalg.norm(
        P[IDX["l_wrist"]] - P[IDX["l_elbow"]]
    )
    assert (
        np.linalg.norm(hand - targets["l_wrist"]) < 1e-6
        and np.linalg.norm(P[IDX["r_ankle"]] - targets["r_ankle"]) < 1e-6
    )
    # the numpy FK agrees with the body model's joints for that pose
    with torch.no_grad():
        j = anny_body(None, torch.as_tensor(pose[None], dtype=torch.float32)).joints[0].double().numpy()
    np.testing.assert_allclose(j, P, atol=1e-4)


def test_every_category_has_archetypes_including_non_contact():
    from hoi.objects import CATEGORIES

    contact_free = 0
    for c in CATEGORIES:
        arch = load_archetypes(c)
        assert 2 <= len(arch) <= 4
        contact_free += sum(not a.contact for a in arch)
    assert contact_free >= 1


def test_bad_archetype_files_name_the_problem():
    good = {"category": "basketball", "archetypes": [{"name": "a", "object": {"point": [0, 0, 0], "at": [0, 0, 0]}}]}
    parse_archetypes(good, "x.yaml")
    bad = copy.deepcopy(good)
    bad["archetypes"][0]["pose"] = {"tail": [0, 0, 0]}
    with pytest.raises(ArchetypeError, match="x.yaml.*unknown joint 'tail'"):
        parse_archetypes(bad, "x.yaml")
    bad = copy.deepcopy(good)
    del bad["archetypes"][0]["object"]["at"]
    with pytest.raises(ArchetypeError, match="missing field 'at'"):
        parse_archetypes(bad, "x.yaml")
    bad = copy.deepcopy(good)
    bad["archetypes"][0]["reach"] = {"nose": {"body": [0, 0, 0]}}
    with pytest.raises(ArchetypeError, match="not a limb end"):
        parse_archetypes(bad, "x.yaml")
    with pytest.raises(ValueError, match="unknown object category"):
        load_archetypes("sofa")
