import copy
from pathlib import Path

import numpy as np
import pytest
import torch

from hoi.config import load_config_file, world_settings
from hoi.io import read_table
from hoi.objects import load_template
from hoi.render import rasterize
from hoi.synth import ArchetypeError, load_archetypes, synthetic_videos
from hoi.synth.archetypes import parse_archetypes
from hoi.synth.ik import IDX, forward_kinematics, solve_limbs
from hoi.synth.world import render_category
from hoi.tables import decode_correspondence, read_manifest
from hoi.tables.detections import SCHEMA as DET_SCHEMA
from hoi.tables.truth import SCHEMA as GT_SCHEMA

SCHEMA = "workflow/schemas/config.schema.yaml"


@pytest.fixture(scope="module", params=["static", "wild"])
def tiny_settings(request):
    """The tiny world's settings (config/test.yaml over config.yaml, as Snakemake merges them): the default
    in-the-wild world (camera path, sizes, grips, inversions), and with config/world_static.yaml the static one."""
    overlays = ["config/test.yaml"] + (["config/world_static.yaml"] if request.param == "static" else [])
    s = world_settings(load_config_file("config/config.yaml", SCHEMA, overlays), "basketball")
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
        {"train": out / "gt.parquet", "test": out / "gt_test.parquet"},
        {"train": out / "det.parquet", "test": out / "det_test.parquet"},
        out / "manifest.csv",
    )
    return out, summary


def _both(out, name, schema):
    """The world's train and test tables of one kind, as one table (train rows first) and the metadata."""
    a, meta = read_table(out / f"{name}.parquet", schema)
    b, _ = read_table(out / f"{name}_test.parquet", schema)
    both = {k: (np.concatenate([a[k], b[k]]) if isinstance(a[k], np.ndarray) else a[k] + b[k]) for k in a}
    assert set(a["split"] if "split" in a else ["train"]) == {"train"}
    return both, meta


def test_the_world_writes_the_input_contract(tiny_world, tiny_settings):
    """The world's manifest lists every video with its split and the tables it wrote, as a user's would."""
    out, _ = tiny_world
    m = read_manifest(out / "manifest.csv", ["basketball", "cello"])
    assert set(m.entries) == {"basketball"}
    assert m["basketball"] == synthetic_videos(tiny_settings["videos"], 7, "basketball")
    for v, e in m.entries["basketball"].items():
        assert Path(e.path) == out / "videos" / f"{v}.mp4" and Path(e.path).is_file()
        suffix = "" if e.split == "train" else "_test"  # one table per split
        assert Path(e.detections) == out / f"det{suffix}.parquet" and Path(e.truth) == out / f"gt{suffix}.parquet"
    row = (out / "manifest.csv").read_text().splitlines()[1].split(",")
    assert row[2].startswith("videos/") and row[4].startswith("det") and "/" not in row[4] + row[5]  # relative
    _, meta = _both(out, "gt", GT_SCHEMA)
    assert meta["archetypes"] and len(set(meta["archetypes"])) == len(meta["archetypes"])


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
        {"train": again / "gt.parquet", "test": again / "gt_test.parquet"},
        {"train": again / "det.parquet", "test": again / "det_test.parquet"},
        again / "manifest.csv",
    )
    a, _ = _both(out, "gt", GT_SCHEMA)
    b, _ = _both(again, "gt", GT_SCHEMA)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
    other = tmp_path / "other"
    render_category(
        "basketball",
        tiny_settings,
        8,
        anny_body,
        other / "videos",
        {"train": other / "gt.parquet", "test": other / "gt_test.parquet"},
        {"train": other / "det.parquet", "test": other / "det_test.parquet"},
        other / "manifest.csv",
    )
    c, _ = _both(other, "gt", GT_SCHEMA)
    assert not np.array_equal(a["cam_R"], c["cam_R"])


def test_ground_truth_keypoints_project_onto_the_rendered_silhouettes(tiny_world, anny_body):
    out, summary = tiny_world
    gt, meta = _both(out, "gt", GT_SCHEMA)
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
    gt, _ = _both(out, "gt", GT_SCHEMA)
    det, _ = _both(out, "det", DET_SCHEMA)
    err = np.linalg.norm(det["keypoints"] - gt["kps_2d"][:, :22], axis=-1)
    conf = det["keypoint_conf"]
    assert 1.0 < np.median(err[conf > 0.7]) < 8.0
    assert np.all((conf >= 0) & (conf <= 1)) and (conf == 0).any()
    # the body estimate's depth is off (assumed focal length) but its rotation is close
    depth_ratio = det["est_cam_T"][:, 2] / gt["cam_T"][:, 2]
    assert np.median(depth_ratio) > 5
    # every frame has its correspondence map (test frames for the fits, train frames for the validation fits)
    for split in ("test", "train"):
        rows = [i for i, s in enumerate(gt["split"]) if s == split]
        assert rows and all(len(det["correspondence"][i]) > 0 for i in rows)
        i = max(rows, key=lambda i: gt["visible_object_px"][i])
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
