"""Tests of hoi.data.behave: BEHAVE's layout -> the input contract, checked against the fixture's world-frame
geometry (written the way the toolkit reads it), and the bad files each with an error naming the file."""

from __future__ import annotations

import pickle
import shutil

import cv2
import numpy as np
import pytest
from behave_fixture import KINECTS, OBJECT, write_behave_fixture

from hoi.body import build_body_model
from hoi.data.behave import behave_template, behave_videos, read_behave_video, write_behave_contract
from hoi.io import read_table
from hoi.io.safe_pickle import UnsafePickleError
from hoi.tables import unpack_mask


@pytest.fixture(scope="module")
def behave(tmp_path_factory):
    d = tmp_path_factory.mktemp("behave")
    expected = write_behave_fixture(d / "root", d / "SMPLH_MALE.pkl")
    return d / "root", d / "SMPLH_MALE.pkl", expected


def _copy(behave, tmp_path):
    root = tmp_path / "root"
    shutil.copytree(behave[0], root)
    return root


def test_videos_are_the_kinect_views_of_the_split_sequences(behave):
    root, _, _ = behave
    vids = behave_videos(root, OBJECT)
    assert vids == {
        f"{s}.k{k}": sp
        for s, sp in (("Date01_Sub01_boxsmall_hand", "train"), ("Date02_Sub02_boxsmall_lift", "test"))
        for k in sorted(KINECTS)
    }
    assert behave_videos(root, "chairwood") == {}


def test_the_contract_reproduces_the_fixtures_geometry(behave, tmp_path):
    """The truth's camera, body and object put the joints and the object where the fixture's Kinects saw them;
    the detections hold the masks' boxes, the OpenPose keypoints and clicks inside the object's mask."""
    root, model, expected = behave
    body = build_body_model("smplh", model_path=model)
    vids = behave_videos(root, OBJECT)
    out = {
        "frame_lists": {v: tmp_path / f"{v}.frames.csv" for v in vids},
        "detections": {s: tmp_path / f"{s}.detections.parquet" for s in ("train", "test")},
        "truth": {s: tmp_path / f"{s}.truth.parquet" for s in ("train", "test")},
    }
    counts = write_behave_contract(root, OBJECT, vids, body, **out, template_path=tmp_path / f"{OBJECT}.npz")
    assert counts == {"train": 8, "test": 8}
    template = behave_template(root, OBJECT)
    for split in ("train", "test"):
        truth, _ = read_table(out["truth"][split], "truth")
        det, _ = read_table(out["detections"][split], "detections")
        assert set(truth["split"]) == {split}
        for i, (video, fid) in enumerate(zip(truth["video"], truth["frame_id"])):
            seq, k = video.rsplit(".k", 1)
            e = expected[(seq, int(fid), int(k))]
            # joints: our projection (half-integer pixel centres) = the Kinect's (integer centres) + 0.5
            np.testing.assert_allclose(truth["kps_2d"][i][:22] - 0.5, e["joints_px"], atol=1e-3)
            R, T = np.asarray(truth["cam_R"][i]), np.asarray(truth["cam_T"][i])
            obj = template.vertices @ np.asarray(truth["obj_R"][i]).T + truth["obj_t"][i]
            np.testing.assert_allclose(obj @ R.T + T, e["object_vertices_cam"], atol=1e-5)
            # the object's pose relative to the body is the same for every Kinect, and is R_go^T (X - trans)
            np.testing.assert_allclose(truth["obj_R"][i], e["R_go"].T @ e["obj_R_world"], atol=1e-9)
            np.testing.assert_allclose(truth["obj_t"][i], e["R_go"].T @ (e["obj_t_world"] - e["trans"]), atol=1e-9)
            assert truth["archetype"][i] == f"{seq}@t{int(fid) // 30:04d}.000"
            mask = unpack_mask(det["object_mask"][i], 72, 96)
            ys, xs = np.nonzero(mask)
            np.testing.assert_allclose(det["object_box"][i], [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
            conf = np.asarray(det["keypoint_conf"][i])
            assert (conf > 0).sum() == 12
            np.testing.assert_allclose(det["keypoints"][i][conf > 0] - 0.5, e["joints_px"][conf > 0], atol=1e-6)
            clicks = np.asarray(det["object_clicks"][i])
            ok = clicks[:, 2] >= 0
            assert ok.sum() >= 4
    lines = out["frame_lists"]["Date02_Sub02_boxsmall_lift.k0"].read_text().splitlines()
    assert lines[0] == "frame_id,path" and [ln.split(",")[0] for ln in lines[1:]] == ["30", "60", "90", "120"]
    assert lines[1].endswith("Date02_Sub02_boxsmall_lift/t0001.000/k0.color.jpg")


def test_a_missing_calibration_names_the_file(behave, tmp_path):
    root = _copy(behave, tmp_path)
    body = build_body_model("smplh", model_path=behave[1])
    (root / "calibs/intrinsics/0/calibration.json").unlink()
    with pytest.raises(ValueError, match=r"calibs/intrinsics/0/calibration.json: the calibration of Kinect 0 not"):
        read_behave_video(root, OBJECT, "Date01_Sub01_boxsmall_hand.k0", "train", behave_template(root, OBJECT), body)


def test_a_fit_with_a_disallowed_pickle_class_is_refused(behave, tmp_path):
    class Evil:
        def __reduce__(self):
            import os

            return (os.system, ("echo pwned",))

    root = _copy(behave, tmp_path)
    body = build_body_model("smplh", model_path=behave[1])
    fit = root / "sequences/Date01_Sub01_boxsmall_hand/t0002.000/person/fit02/person_fit.pkl"
    fit.write_bytes(pickle.dumps({"pose": Evil()}))
    with pytest.raises(UnsafePickleError, match=r"t0002.000/person/fit02/person_fit.pkl.*system"):
        read_behave_video(root, OBJECT, "Date01_Sub01_boxsmall_hand.k1", "train", behave_template(root, OBJECT), body)
    fit.write_bytes(pickle.dumps({"pose": np.zeros(156), "trans": np.zeros(3)}))
    with pytest.raises(ValueError, match=r"person_fit.pkl: missing field 'betas'"):
        read_behave_video(root, OBJECT, "Date01_Sub01_boxsmall_hand.k1", "train", behave_template(root, OBJECT), body)


def test_a_mask_of_the_wrong_size_names_the_file(behave, tmp_path):
    root = _copy(behave, tmp_path)
    body = build_body_model("smplh", model_path=behave[1])
    mask = root / "sequences/Date02_Sub02_boxsmall_lift/t0003.000/k1.obj_rend_mask.jpg"
    cv2.imwrite(str(mask), np.zeros((10, 12), np.uint8))
    with pytest.raises(ValueError, match=r"t0003.000/k1.obj_rend_mask.jpg: mask of 12 x 10 pixels, .* 96 x 72"):
        read_behave_video(root, OBJECT, "Date02_Sub02_boxsmall_lift.k1", "test", behave_template(root, OBJECT), body)


def test_missing_split_and_unknown_object(behave, tmp_path):
    root = _copy(behave, tmp_path)
    with pytest.raises(ValueError, match="unknown BEHAVE object 'kettle'"):
        behave_template(root, "kettle")
    (root / "split.json").unlink()
    with pytest.raises(ValueError, match=r"split.json: the BEHAVE split file not found"):
        behave_videos(root, OBJECT)
