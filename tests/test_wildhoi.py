"""The WildHOI release reader: a synthetic release in the authors' layout, converted and checked column by column.

The fixture is built from known 3D points (22 joints and the template's object keypoints in the body frame), a
known camera per frame and a known object pose, so the 2.5D rays of the converted table must pass through the
3D points and the object pose must come back in the body frame.
"""

import json
import os
import pickle

import numpy as np
import pytest
import torch

from hoi.data.wildhoi import (
    WildHOILayout,
    convert_wildhoi,
    read_wildhoi_category,
    read_wildhoi_video,
    wildhoi_videos,
)
from hoi.geometry import rays_point_distance
from hoi.io import read_table
from hoi.io.safe_pickle import UnsafePickleError
from hoi.objects import load_template
from hoi.tables import unpack_mask
from hoi.tables.annotations import REQUIRED_COLUMNS, SCHEMA, VERSION, box_iou

CAT, OBJ = "tennis_racket", "tennis"  # release name differs from ours
EXTRA_OBJ_KPS = 2  # the release stores more object keypoints than the template's K; the first K are used


def _rot(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _dump(path, obj):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        pickle.dump(obj, f)


def _project(X_cam, focal, princpt):
    return X_cam[:, :2] / X_cam[:, 2:] * focal + princpt


def _track(
    rng,
    template,
    frame_ids,
    *,
    success=None,
    nan_kps=(),
    annotate=None,
    image_size=None,
    masks=False,
    square_focal=False,
):
    """One track's truth: per frame body-frame points, camera, poses, 2D keypoints, masks."""
    betas = rng.normal(size=10)
    fr = []
    for i, fid in enumerate(frame_ids):
        J = rng.uniform(-0.8, 0.8, size=(22, 3))
        J[0] = 0.0
        R_rel, t_rel, scale = _rot(rng), rng.uniform(-0.3, 0.3, 3), 1.0
        cam_R = _rot(rng)
        cam_T = np.array([0.1, -0.2, 4.0]) + rng.uniform(-0.2, 0.2, 3)
        focal = np.array([1000.0, 1010.0]) + rng.uniform(-5, 5, 2)
        if square_focal:  # the release may store one focal length per frame
            focal[1] = focal[0]
        princpt = np.array([320.0, 240.0])
        f = dict(
            fid=fid,
            J=J,
            cam_R=cam_R,
            cam_T=cam_T,
            focal=focal,
            princpt=princpt,
            betas=betas.copy(),
            body_pose=rng.normal(scale=0.2, size=(21, 3)),
            success=1.0 if success is None else success[i],
        )
        ann = annotate is not None and i in annotate
        if ann:  # the manual pose; the pipeline's camera-frame pose is then something else
            scale = 1.1
            f["ann"] = dict(
                R_rel=R_rel,
                t_rel=t_rel,
                scale=scale,
                betas=rng.normal(size=10),
                body_pose=rng.normal(scale=0.2, size=(21, 3)),
            )
            R_pipe, t_pipe = _rot(rng), rng.uniform(-0.3, 0.3, 3)
        else:
            R_pipe, t_pipe = R_rel, t_rel
        f["R_obj"] = cam_R @ R_pipe
        f["t_obj"] = cam_R @ t_pipe + cam_T
        f["R_rel"], f["t_rel"], f["scale"] = R_rel, t_rel, scale
        O = scale * template.keypoints @ R_rel.T + t_rel
        f["points"] = np.concatenate([J, O])  # body frame, 22 + K
        cam = f["points"] @ cam_R.T + cam_T
        assert (cam[:, 2] > 1).all()
        uv = _project(cam, focal, princpt)
        extra = rng.uniform(0, 600, size=(EXTRA_OBJ_KPS, 2))
        f["smpl_kps"] = np.concatenate([uv[:22], rng.uniform(0, 600, size=(3, 2))])  # 25 joints stored
        f["object_kps"] = np.concatenate([uv[22:], extra])
        if i in nan_kps:
            f["object_kps"][1] = np.nan
        if masks:
            W, H = image_size
            pm = np.zeros((H, W), bool)
            om = np.zeros((H, W), bool)
            pm[100 + i : 300, 200 : 260 + i] = True
            pm[120, 205] = False
            om[250 : 280 + i, 240:400] = True
            f["person_mask"], f["object_mask"] = pm, om
        fr.append(f)
    return fr


def _crop_entry(m):
    ys, xs = np.nonzero(m)
    x1, y1, x2, y2 = xs.min(), ys.min(), xs.max(), ys.max()
    crop = m[y1 : y2 + 1, x1 : x2 + 1]
    return {"mask": np.packbits(crop), "mask_box": np.array([x1, y1, x2, y2]), "mask_shape": crop.shape}


def _write_track(root, video, hoi, frames, *, smplx_arrays=False, focal_scalar=False, image_size=None):
    base = root / OBJ
    ids = [f["fid"] for f in frames]
    focal = np.stack([f["focal"] for f in frames])
    assert not focal_scalar or (focal[:, 0] == focal[:, 1]).all()
    _dump(
        base / "hoi_kps" / video / f"{hoi}_hoi_kps.pkl",
        {
            "frame_ids": ids,
            "smpl_kps_seq": np.stack([f["smpl_kps"] for f in frames]).astype(np.float32),
            "object_kps_seq": np.stack([f["object_kps"] for f in frames]).astype(np.float32),
            "cam_R_seq": np.stack([f["cam_R"] for f in frames]),
            "cam_T_seq": np.stack([f["cam_T"] for f in frames])[:, None],  # (T, 1, 3) as the authors' cam_T
            "focal_seq": focal[:, 0] if focal_scalar else focal,
            "princpt_seq": np.stack([f["princpt"] for f in frames]),
        },
    )
    if smplx_arrays:
        smplx = {
            "frame_id": np.array(ids),
            "betas": np.stack([f["betas"] for f in frames]),
            "body_pose": np.stack([f["body_pose"].reshape(63) for f in frames]),
            "cam_R": np.stack([f["cam_R"] for f in frames]),
            "cam_T": np.stack([f["cam_T"] for f in frames]),
        }
    else:
        smplx = [
            {
                "frame_id": f["fid"],
                "betas": f["betas"],
                "body_pose": f["body_pose"],
                "cam_R": f["cam_R"],
                "cam_T": f["cam_T"][None],
                "focal": list(f["focal"]),
                "princpt": list(f["princpt"]),
                "bbox": np.array([0.0, 0.0, 100.0, 100.0]),
                "left_hand_pose": np.zeros((15, 3)),
            }
            for f in frames
        ]
    _dump(base / "smplx_tuned" / video / f"{hoi}_smplx.pkl", smplx)
    _dump(
        base / "object_pose" / video / f"{hoi}_obj_RT.pkl",
        [{"frame_id": f["fid"], "rotmat": f["R_obj"], "trans": f["t_obj"], "success": f["success"]} for f in frames],
    )
    for f in frames:
        if "person_mask" in f:
            _dump(
                base / "hoi_mask" / video / hoi / f"{f['fid']}.pkl",
                {"human": _crop_entry(f["person_mask"]), "object": _crop_entry(f["object_mask"])},
            )
        if image_size is not None:
            from PIL import Image

            p = base / "images_temp" / video / f"{f['fid']}.jpg"
            p.parent.mkdir(parents=True, exist_ok=True)
            Image.new("RGB", image_size).save(p)
        if "ann" in f:
            a = f["ann"]
            _dump(
                base / "annotation_hoi" / "test" / f"{video}_{hoi}_{f['fid']}.pkl",
                {
                    "smplx_betas": a["betas"],
                    "smplx_body_pose": a["body_pose"],
                    "obj_rel_rotmat": a["R_rel"],
                    "obj_rel_trans": a["t_rel"],
                    "object_scale": np.array([a["scale"]]),
                    "focal": f["focal"],
                    "princpt": f["princpt"],
                    "smplx_lhand_pose": np.zeros((15, 3)),
                },
            )


@pytest.fixture
def release(tmp_path):
    """3 listed tracks in 2 videos (+ one unlisted video) and the truth of every frame."""
    rng = np.random.default_rng(7)
    template = load_template(CAT)
    root = tmp_path / "wildhoi"
    truth = {
        "0000_000": _track(
            rng,
            template,
            ["000010", "000013", "000016", "000019"],
            success=[1, 1, 0, 1],
            masks=True,
            image_size=(800, 600),
        ),
        "0000_001": _track(rng, template, ["000100", "000101", "000102"], nan_kps=(1,), square_focal=True),
        "0001_000": _track(rng, template, ["000005", "000006", "000007"], annotate={0}),
    }
    _write_track(root, "0000", "000", truth["0000_000"], image_size=(800, 600))
    _write_track(root, "0000", "001", truth["0000_001"], smplx_arrays=True, focal_scalar=True)
    _write_track(root, "0001", "000", truth["0001_000"])
    _write_track(root, "0002", "000", _track(rng, template, ["000001"]))  # not in the split: left out
    (root / "train_test_split.json").write_text(
        json.dumps(
            {
                OBJ: {"train_videos": ["0000"], "test_videos": ["0001"], "test_frames": ["0001_000_000005"]},
                "barbell": {"train_videos": ["0002"]},
            }
        )
    )
    return root, truth


def test_videos_and_split(release):
    root, _ = release
    assert wildhoi_videos(root, CAT) == {"0000_000": "train", "0000_001": "train", "0001_000": "test"}


def test_split_file_in_category_dir_without_object_key(release):
    root, _ = release
    (root / "train_test_split.json").unlink()
    (root / OBJ / "train_test_split.json").write_text(json.dumps({"train_videos": ["0000", "0002"]}))
    # only a train list: every other video is test
    assert wildhoi_videos(root, CAT) == {
        "0000_000": "train",
        "0000_001": "train",
        "0001_000": "test",
        "0002_000": "train",
    }


def test_convert_every_column(release, tmp_path):
    root, truth = release
    template = load_template(CAT)
    K_obj = template.num_keypoints
    paths = convert_wildhoi(root, CAT, tmp_path / "results")
    assert sorted(p.name for p in paths) == ["0000_000.parquet", "0000_001.parquet", "0001_000.parquet"]
    assert all(p.parent == tmp_path / "results" for p in paths)
    for path in paths:
        vid = path.stem
        cols, meta = read_table(path, SCHEMA, VERSION)
        assert set(REQUIRED_COLUMNS) <= set(cols)
        frames = truth[vid]
        n = len(frames)
        split = "test" if vid.startswith("0001") else "train"
        assert meta["category"] == CAT and meta["source"] == "wildhoi" and meta["body"] == "smplx"
        assert meta["video"] == vid and meta["split"] == split
        assert meta["keypoint_names"][:22][0] == "joint:pelvis" and len(meta["keypoint_names"]) == 22 + K_obj
        assert meta["keypoint_names"][22:] == list(template.keypoint_names)
        assert cols["video"] == [vid] * n and cols["split"] == [split] * n
        np.testing.assert_array_equal(cols["frame_id"], [int(f["fid"]) for f in frames])
        np.testing.assert_allclose(cols["timestamp"], [int(f["fid"]) / 30.0 for f in frames])
        for i, f in enumerate(frames):
            np.testing.assert_allclose(cols["cam_R"][i], f["cam_R"], atol=1e-12)
            np.testing.assert_allclose(cols["cam_T"][i], f["cam_T"], atol=1e-12)
            np.testing.assert_allclose(cols["K"][i], [*f["focal"], *f["princpt"]], atol=1e-12)
            a = f.get("ann", f)
            np.testing.assert_allclose(cols["betas"][i], a["betas"], atol=1e-12)
            np.testing.assert_allclose(cols["body_pose"][i], a["body_pose"], atol=1e-12)
            # the object pose back in the body frame (camera-frame pose converted, or the annotation's)
            np.testing.assert_allclose(cols["obj_R"][i], f["R_rel"], atol=1e-9)
            np.testing.assert_allclose(cols["obj_t"][i], f["t_rel"], atol=1e-9)
            assert cols["obj_scale"][i] == pytest.approx(f["scale"])
            uv = np.concatenate([f["smpl_kps"][:22], f["object_kps"][:K_obj]])
            np.testing.assert_allclose(cols["hoi_kps_2d"][i], uv, atol=1e-3)  # float32 in the release
            np.testing.assert_allclose(cols["keypoints"][i], f["smpl_kps"][:22], atol=1e-3)
        assert cols["obj_articulation"].shape == (n, 1) and (cols["obj_articulation"] == 0).all()
        for c in ("body_residual_px", "body_residual_px_init", "object_residual_px"):
            assert np.isnan(cols[c]).all()

        # 2.5D: the camera centre, and every ray through its known 3D point
        ok = np.isfinite(cols["hoi_kps_2d"].reshape(n, -1)).all(1)
        for i, f in enumerate(frames):
            np.testing.assert_allclose(cols["x25d"][i, -1], -f["cam_R"].T @ f["cam_T"], atol=1e-9)
            if ok[i]:
                d = rays_point_distance(torch.tensor(cols["x25d"][i]), torch.tensor(f["points"])).numpy()
                assert d.max() < 1e-5, d  # float32 pixels at ~4 m
                # independent round trip: our template placed with the converted pose lies on the object rays
                O = cols["obj_scale"][i] * template.keypoints @ cols["obj_R"][i].T + cols["obj_t"][i]
                d = rays_point_distance(torch.tensor(cols["x25d"][i, 22:]), torch.tensor(O)).numpy()
                assert d.max() < 1e-5, d
            else:  # dropped for a NaN keypoint: its ray is NaN, the others still pass through their points
                fin = np.isfinite(cols["hoi_kps_2d"][i]).all(-1)
                assert not fin.all() and np.isnan(cols["x25d"][i, :-1][~fin]).all()
                t = torch.tensor(cols["x25d"][i, -1])
                d = torch.linalg.norm(
                    torch.linalg.cross(
                        torch.tensor(f["points"][fin]) - t, torch.tensor(cols["x25d"][i, :-1][fin]), dim=-1
                    ),
                    dim=-1,
                )
                assert d.max() < 1e-5
        np.testing.assert_array_equal(cols["keypoint_conf"], np.isfinite(cols["keypoints"]).all(-1).astype(float))

        # kept / drop_reason
        if vid == "0000_000":
            assert cols["kept"].tolist() == [True, True, False, True]
            assert cols["drop_reason"][2].startswith("object pose failed")
            assert cols["drop_reason"][0] == cols["drop_reason"][1] == cols["drop_reason"][3] == ""
        elif vid == "0000_001":
            assert cols["kept"].tolist() == [True, False, True]
            assert cols["drop_reason"] == ["", "2D keypoints not finite", ""]
        else:
            assert cols["kept"].all() and meta["test_annotated_frames"] == [5]

        # masks, boxes and image size
        if vid == "0000_000":
            assert (cols["width"] == 800).all() and (cols["height"] == 600).all()
            assert meta["image_size_source"] == ["image"]
            for i, f in enumerate(frames):
                for which in ("person", "object"):
                    m = unpack_mask(cols[f"{which}_mask"][i], 600, 800)
                    np.testing.assert_array_equal(m, f[f"{which}_mask"])
                    ys, xs = np.nonzero(f[f"{which}_mask"])
                    np.testing.assert_array_equal(
                        cols[f"{which}_box"][i], [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
                    )
            np.testing.assert_allclose(cols["box_iou"], box_iou(cols["person_box"], cols["object_box"]))
            assert (cols["box_iou"] > 0).all()
        else:  # no masks, no images: empty masks, NaN boxes, size from 2 * princpt
            assert cols["person_mask"] == [b""] * n and cols["object_mask"] == [b""] * n
            assert np.isnan(cols["person_box"]).all() and np.isnan(cols["object_box"]).all()
            assert (cols["box_iou"] == 0).all()
            assert (cols["width"] == 640).all() and (cols["height"] == 480).all()
            assert meta["image_size_source"] == ["2*princpt"]


def test_read_category_matches_tables(release):
    root, truth = release
    tables = read_wildhoi_category(root, CAT)
    assert sorted(tables) == sorted(truth)
    assert tables["0000_001"]["kept"].tolist() == [True, False, True]


def test_template_alignment_is_applied(release):
    root, truth = release
    R_a = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    t_a = np.array([0.0, 0.1, 0.0])
    layout = WildHOILayout(template_align={CAT: (R_a, t_a)})
    cols, meta = read_wildhoi_video(root, CAT, "0000_000", layout)
    f = truth["0000_000"][0]
    np.testing.assert_allclose(cols["obj_R"][0], f["R_rel"] @ R_a, atol=1e-9)
    np.testing.assert_allclose(cols["obj_t"][0], f["R_rel"] @ t_a + f["t_rel"], atol=1e-9)
    assert meta["template_align"] == "given"


class _Evil:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_malicious_pickle_is_refused(release, tmp_path):
    root, _ = release
    marker = tmp_path / "pwned"
    bad = root / OBJ / "smplx_tuned" / "0000" / "000_smplx.pkl"
    _dump(bad, [{"frame_id": "000010", "betas": _Evil(marker)}])
    with pytest.raises(UnsafePickleError, match=r"000_smplx\.pkl.*(posix|os|nt)\.system"):
        convert_wildhoi(root, CAT, tmp_path / "results")
    assert not marker.exists()
    assert not (tmp_path / "results").exists()  # nothing written when a track fails


def _edit_kps(root, video, hoi, fn):
    path = root / OBJ / "hoi_kps" / video / f"{hoi}_hoi_kps.pkl"
    with open(path, "rb") as fh:
        d = pickle.load(fh)  # our own fixture file
    fn(d)
    _dump(path, d)
    return path


def test_missing_field_names_file_and_field(release, tmp_path):
    root, _ = release
    _edit_kps(root, "0000", "001", lambda d: d.pop("cam_R_seq"))
    with pytest.raises(ValueError, match=r"0000/001_hoi_kps\.pkl: missing field 'cam_R'"):
        convert_wildhoi(root, CAT, tmp_path / "results")


def test_nan_field_names_file_and_field(release, tmp_path):
    root, _ = release

    def nan(d):
        d["focal_seq"][1] = np.nan

    _edit_kps(root, "0001", "000", nan)
    with pytest.raises(ValueError, match=r"0001/000_hoi_kps\.pkl: field 'focal' .*NaN.*000006"):
        read_wildhoi_video(root, CAT, "0001_000")


def test_nan_in_records_names_file_and_field(release):
    root, _ = release
    path = root / OBJ / "smplx_tuned" / "0000" / "000_smplx.pkl"
    with open(path, "rb") as fh:
        recs = pickle.load(fh)
    recs[3]["betas"] = recs[3]["betas"].copy()
    recs[3]["betas"][0] = np.inf
    _dump(path, recs)
    with pytest.raises(ValueError, match=r"000_smplx\.pkl: field 'betas' .*NaN or infinite.*000019"):
        read_wildhoi_video(root, CAT, "0000_000")


def test_wrong_shape_and_misaligned_frames(release):
    root, _ = release
    _edit_kps(root, "0000", "001", lambda d: d.__setitem__("cam_T_seq", d["cam_T_seq"][..., :2]))
    with pytest.raises(ValueError, match=r"001_hoi_kps\.pkl: field 'cam_T' .*shape \(1, 2\), expected \(3,\)"):
        read_wildhoi_video(root, CAT, "0000_001")
    _edit_kps(root, "0000", "000", lambda d: d.__setitem__("frame_ids", ["000010", "000013", "000016", "000099"]))
    with pytest.raises(ValueError, match=r"000_smplx\.pkl: no entry for frames \[99\]"):
        read_wildhoi_video(root, CAT, "0000_000")


def test_test_annotation_intrinsics_must_agree(release):
    root, _ = release
    path = root / OBJ / "annotation_hoi" / "test" / "0001_000_000005.pkl"
    with open(path, "rb") as fh:
        d = pickle.load(fh)
    d["focal"] = d["focal"] * 1.5
    _dump(path, d)
    with pytest.raises(ValueError, match=r"0001_000_000005\.pkl: field 'focal'"):
        read_wildhoi_video(root, CAT, "0001_000")


def test_full_image_mask_gives_size_and_box(release):
    root, truth = release
    W, H = 500, 400
    pm = np.zeros((H, W), bool)
    pm[50:120, 30:90] = True
    _dump(root / OBJ / "hoi_mask" / "0000" / "001" / "000100.pkl", {"human": pm.astype(np.uint8), "object": None})
    cols, meta = read_wildhoi_video(root, CAT, "0000_001")
    assert (cols["width"][0], cols["height"][0]) == (W, H)
    assert (cols["width"][1], cols["height"][1]) == (640, 480)  # no mask file: 2 * princpt
    assert meta["image_size_source"] == ["2*princpt", "mask"]
    np.testing.assert_array_equal(unpack_mask(cols["person_mask"][0], H, W), pm)
    np.testing.assert_array_equal(cols["person_box"][0], [30, 50, 90, 120])
    assert cols["object_mask"][0] == b"" and np.isnan(cols["object_box"][0]).all()


def test_the_release_becomes_the_input_contract(release, tmp_path):
    """The converter's contract tables: per split the detections with the release pipeline's own estimates (the
    test tracks' annotated frames only), and the truth of the test annotations; the tracks' image folders."""
    from hoi.data.wildhoi import wildhoi_frames_folder, write_wildhoi_contract
    from hoi.tables import video_tables

    root, truth = release
    videos = wildhoi_videos(root, CAT)
    folders = {s: video_tables(tmp_path / s, list(videos)) for s in ("train", "test")}
    for s in ("train", "test"):
        (tmp_path / s).mkdir()
    det_paths = {"train": tmp_path / "train.det.parquet", "test": tmp_path / "test.det.parquet"}
    counts = write_wildhoi_contract(root, CAT, videos, folders, det_paths, tmp_path / "truth.parquet")
    assert counts == {"train.detections": 7, "test.detections": 1, "test.truth": 1}
    train, _ = read_table(det_paths["train"], "detections")
    test, _ = read_table(det_paths["test"], "detections")
    gt, _ = read_table(tmp_path / "truth.parquet", "truth")
    assert test["video"] == ["0001_000"] and test["frame_id"].tolist() == [5] and gt["frame_id"].tolist() == [5]
    f = truth["0001_000"][0]
    # the estimate is the pipeline's camera-frame pose, the truth the manual body-frame annotation
    np.testing.assert_allclose(test["est_obj_R"][0], f["R_obj"], atol=1e-6)
    np.testing.assert_allclose(test["est_obj_t"][0], f["t_obj"], atol=1e-6)
    np.testing.assert_allclose(test["est_betas"][0], f["betas"])
    np.testing.assert_allclose(gt["obj_R"][0], f["ann"]["R_rel"], atol=1e-6)
    np.testing.assert_allclose(gt["betas"][0], f["ann"]["betas"])
    assert gt["obj_scale"][0] == pytest.approx(1.1)
    assert test["correspondence"] == [b""] and np.isnan(test["object_clicks"][..., :2]).all()
    g = truth["0000_000"][1]
    row = [i for i, (v, fid) in enumerate(zip(train["video"], train["frame_id"])) if (v, fid) == ("0000_000", 13)][0]
    np.testing.assert_allclose(train["est_cam_T"][row], g["cam_T"])
    np.testing.assert_allclose(train["est_focal"][row], g["focal"], rtol=1e-6)
    assert (tmp_path / "train/0000_000.parquet").exists() and (tmp_path / "test/0001_000.parquet").exists()
    assert wildhoi_frames_folder(root, CAT, "0000_000") == str(root / OBJ / "images_temp/0000")
