"""The HMR converter (hoi.data.hmr): an SMPL tool's output round-trips to the contract's body frame and camera, the
4D-Humans crop camera against its closed form, the merge into a detections table, and clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from test_body import _write_tiny_smpl  # the tiny SMPL model file helper (tests/ is on sys.path)

from hoi.annotate.pipeline import check_detections
from hoi.body import build_body_model
from hoi.data.hmr import HMR2_FOCAL_PER_PIXEL, convert_estimates, merge_estimates, read_estimates
from hoi.io import read_table, table_metadata, write_table
from hoi.tables import detections as det_table
from hoi.tables.detections import default_body_estimate

ROOT = Path(__file__).resolve().parents[1]
N = 4


@pytest.fixture(scope="module")
def smpl(tmp_path_factory):
    """The tool's SMPL model file (tiny, written here) and the project's SMPL body on it (float64)."""
    path = tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl"
    _write_tiny_smpl(path, seed=5)
    return path, build_body_model("smpl", model_path=path).double()


def _tool_output(body, seed=0):
    """What an SMPL HMR tool gives: rotations (root + 23 joints), betas, a translation; and its camera-frame vertices
    (smplx's forward with the global orientation and translation: the tool's own model)."""
    rng = np.random.default_rng(seed)
    rot = Rotation.random(N * 24, random_state=seed).as_rotvec().reshape(N, 24, 3)
    rot[:, 1:] *= 0.3  # a plausible body; any root orientation
    rot[:, 22:] = 0  # SMPL's two hand joints at rest (the contract's bodies have the 21 body joints only)
    betas = rng.standard_normal((N, 10))
    transl = np.column_stack([rng.uniform(-0.5, 0.5, N), rng.uniform(-0.5, 0.5, N), rng.uniform(3, 6, N)])
    t = lambda a: torch.as_tensor(a, dtype=torch.float64)  # noqa: E731
    with torch.no_grad():
        out = body.smpl(
            betas=t(betas), body_pose=t(rot[:, 1:].reshape(N, 69)), global_orient=t(rot[:, 0]), transl=t(transl)
        )
        rest = body.smpl(betas=t(betas), body_pose=t(rot[:, 1:].reshape(N, 69)), global_orient=t(rot[:, 0]))
    est = {"frame_id": np.arange(10, 10 + N), "betas": betas, "transl": transl, "focal": np.array(1200.0)}
    est["princpt"] = np.array([320.0, 240.0])
    return est, rot, out.vertices.numpy(), rest.joints[:, 0].numpy()


def _in_camera(body, cols):
    """The contract's reading of the estimate: the body posed in its body frame, then ``cam_R X + cam_T``."""
    with torch.no_grad():
        X = body(torch.as_tensor(cols["est_betas"]), torch.as_tensor(cols["est_body_pose"])).vertices.numpy()
    return np.einsum("nij,nvj->nvi", cols["est_cam_R"], X) + cols["est_cam_T"][:, None]


@pytest.mark.parametrize("layout", ["axis-angle (N, 72)", "matrices (N, 24, 3, 3)", "split matrices"])
def test_an_smpl_tools_output_round_trips_to_the_body_frame_and_camera(smpl, layout):
    path, body = smpl
    est, rot, V_tool, _ = _tool_output(body)
    if layout == "axis-angle (N, 72)":
        est["pose"] = rot.reshape(N, 72)
    elif layout == "matrices (N, 24, 3, 3)":
        est["pose"] = Rotation.from_rotvec(rot.reshape(-1, 3)).as_matrix().reshape(N, 24, 3, 3)
    else:  # 4D-Humans' pred_smpl_params: global_orient (N, 1, 3, 3), body_pose (N, 23, 3, 3)
        R = Rotation.from_rotvec(rot.reshape(-1, 3)).as_matrix().reshape(N, 24, 3, 3)
        est["global_orient"], est["body_pose"] = R[:, :1], R[:, 1:]
    cols = convert_estimates(est, "tool.npz", model="smpl", body="smpl", model_file=path)
    assert {k: v.shape for k, v in cols.items() if k.startswith("est_")} == {
        "est_betas": (N, 10),
        "est_body_pose": (N, 21, 3),
        "est_cam_R": (N, 3, 3),
        "est_cam_T": (N, 3),
        "est_focal": (N, 2),
        "est_princpt": (N, 2),
    }
    np.testing.assert_array_equal(cols["frame_id"], est["frame_id"])
    np.testing.assert_allclose(cols["est_betas"], est["betas"])
    np.testing.assert_allclose(cols["est_focal"], 1200.0)
    np.testing.assert_allclose(cols["est_princpt"], [[320, 240]] * N)
    R_body = Rotation.from_rotvec(cols["est_body_pose"].reshape(-1, 3)).as_matrix()  # the same joint rotations
    np.testing.assert_allclose(R_body, Rotation.from_rotvec(rot[:, 1:22].reshape(-1, 3)).as_matrix(), atol=1e-9)
    np.testing.assert_allclose(cols["est_cam_R"], Rotation.from_rotvec(rot[:, 0]).as_matrix(), atol=1e-9)
    np.testing.assert_allclose(_in_camera(body, cols), V_tool, atol=1e-6)  # the tool's mesh, to the micrometre


def test_the_pelvis_key_an_opengl_camera_and_another_run_body(smpl):
    path, body = smpl
    est, rot, V_tool, pelvis = _tool_output(body, seed=1)
    est["pose"] = rot
    want = convert_estimates(est, "tool.npz", body="smpl", model_file=path)
    with_pelvis = convert_estimates({**est, "pelvis": pelvis}, "tool.npz", body="smpl")  # no model file needed
    for k, v in want.items():
        np.testing.assert_allclose(with_pelvis[k], v, atol=1e-9, err_msg=k)
    F = np.diag([1.0, -1, -1])  # the same tool in OpenGL axes (y up, z backwards): its mesh is F V
    R_gl = F @ Rotation.from_rotvec(rot[:, 0]).as_matrix()
    gl = {**est, "pose": np.concatenate([Rotation.from_matrix(R_gl).as_rotvec()[:, None], rot[:, 1:]], 1)}
    gl["transl"] = (est["transl"] + pelvis) @ F.T - pelvis  # F (R X' + J0 + t) = R_gl X' + J0 + t_gl
    opengl = convert_estimates(gl, "tool.npz", body="smpl", model_file=path, camera="opengl")
    np.testing.assert_allclose(_in_camera(body, opengl), V_tool, atol=1e-6)
    anny = convert_estimates(est, "tool.npz", body="anny", model_file=path)  # the run's body is not the tool's
    assert anny["est_betas"].shape == (N, 6) and not anny["est_betas"].any()  # its mean shape, refit later
    for k in ("est_body_pose", "est_cam_R", "est_cam_T"):
        np.testing.assert_allclose(anny[k], want[k], err_msg=k)  # the pose and the camera kept
    smplx = convert_estimates(est, "tool.npz", model="smplx", body="smpl", model_file=path)
    assert not smplx["est_betas"].any()


def test_4d_humans_crop_camera_against_its_closed_form():
    W, H, s, tx, ty = 640.0, 480.0, 0.8, 0.05, -0.1
    base = {"frame_id": np.arange(3), "betas": np.zeros((3, 10)), "pose": np.zeros((3, 24, 3))}
    f = HMR2_FOCAL_PER_PIXEL * max(W, H)  # the demo's scaled focal length, 5000 / 256 * 640 = 12500
    assert f == 12500.0
    # a crop that is the whole image: t = (tx, ty, 2 f / (s max(W, H)))
    full = convert_estimates(
        {**base, "pred_cam": np.tile([s, tx, ty], (3, 1))},
        "hmr2.npz",
        translation="pelvis",
        pred_cam=True,
        image_size=(W, H),
    )
    np.testing.assert_allclose(full["est_cam_T"], [[tx, ty, 2 * f / (s * W)]] * 3)
    np.testing.assert_allclose(full["est_focal"], [[f, f]] * 3)
    np.testing.assert_allclose(full["est_princpt"], [[W / 2, H / 2]] * 3)
    # a box elsewhere, no offset: the origin projects to the box centre at depth 2 f / (s b)
    boxes = {"box_center": np.array([[100.0, 80], [500, 400], [320, 240]]), "box_size": np.array([200.0, 150, 300])}
    cam = {**base, **boxes, "pred_cam": np.tile([s, 0, 0], (3, 1)), "img_size": np.array([W, H])}
    out = convert_estimates(cam, "hmr2.npz", translation="pelvis", pred_cam=True, focal=1000.0)
    T = out["est_cam_T"]
    np.testing.assert_allclose(T[:, 2], 2 * 1000.0 / (s * boxes["box_size"]))
    np.testing.assert_allclose(T[:, :2] / T[:, 2:] * 1000.0 + [W / 2, H / 2], boxes["box_center"])
    np.testing.assert_allclose(out["est_focal"], 1000.0)


def _detections(path, frames=(9, 10, 11, 12, 13), video="serve_01", other=("other", (0, 1))):
    """A detections table without a body estimate: ``video``'s frames and another video's."""
    vids = [video] * len(frames) + [other[0]] * len(other[1])
    n = len(vids)
    rng = np.random.default_rng(0)
    clicks = np.full((n, 4, 3), np.nan)
    clicks[:, :, 2] = -1
    cols = {
        "video": vids,
        "frame_id": np.array(list(frames) + list(other[1])),
        "person_box": np.tile([100.0, 50, 200, 400], (n, 1)),
        "object_box": np.tile([180.0, 100, 260, 300], (n, 1)),
        "person_mask": [b""] * n,
        "object_mask": [b""] * n,
        "keypoints": rng.uniform(0, 300, (n, 22, 2)),
        "keypoint_conf": np.ones((n, 22)),
        "object_clicks": clicks,
    }
    write_table(path, cols, det_table.SCHEMA, det_table.VERSION, {"category": "tennis_racket", "source": "coco:x"})
    return cols


def test_the_estimates_go_into_their_frames_of_the_detections_table(smpl, tmp_path):
    path, body = smpl
    est, rot, _, _ = _tool_output(body)  # frames 10..13; the table has 9..13: frame 9 keeps the default start
    est["pose"] = rot
    est["frame_id"] = np.array([10, 11, 12, 99])  # 99: not in the table
    cols = convert_estimates(est, "tool.npz", body="smpl", model_file=path)
    table = tmp_path / "det.parquet"
    before = _detections(table)
    n = merge_estimates(table, "serve_01", cols, source="hmr:tool.npz")
    assert n == {"frames": 5, "estimated": 3, "skipped": 1}
    det, meta = read_table(table, det_table.SCHEMA, det_table.VERSION)
    assert meta["body_estimates"] == {"serve_01": "hmr:tool.npz"} and meta["category"] == "tennis_racket"
    for k in det_table.BODY_ESTIMATE:
        np.testing.assert_allclose(det[k][1:4], cols[k][:3], err_msg=k)  # frames 10, 11, 12
    K = np.array([1200.0, 1200, 320, 240])  # the estimates' camera
    start = default_body_estimate(before["person_box"], K, 10, before["keypoints"], before["keypoint_conf"])
    for k in det_table.BODY_ESTIMATE:  # frame 9, frame 13 and the other video: a frame without an estimate's start
        np.testing.assert_allclose(det[k][[0, 4, 5, 6]], start[k][[0, 4, 5, 6]], err_msg=k)
    assert check_detections(det, "serve_01") == [None] * 7  # complete and finite: the annotation takes it
    # a second video's estimates into the same (shared) table: the first's stay
    other = convert_estimates({**est, "frame_id": np.array([0, 1, 2, 3])}, "b.npz", body="smpl", model_file=path)
    assert merge_estimates(table, "other", other, out=tmp_path / "both.parquet", source="hmr:b.npz")["estimated"] == 2
    both, meta = read_table(tmp_path / "both.parquet", det_table.SCHEMA, det_table.VERSION)
    assert meta["body_estimates"] == {"serve_01": "hmr:tool.npz", "other": "hmr:b.npz"}
    np.testing.assert_allclose(both["est_cam_T"][:5], det["est_cam_T"][:5])
    np.testing.assert_allclose(both["est_cam_T"][5:], other["est_cam_T"][:2])
    anny = convert_estimates(est, "tool.npz", body="anny", model_file=path)
    with pytest.raises(ValueError, match=r"det.parquet: its body estimate has 10 betas, the new one 6"):
        merge_estimates(table, "serve_01", anny)
    with pytest.raises(ValueError, match=r"none of the estimates' frames .* are frames of 'serve_01'"):
        merge_estimates(table, "serve_01", {**cols, "frame_id": np.array([50, 51, 52, 53])})
    with pytest.raises(ValueError, match=r"det.parquet: no rows of video 'serve_02'"):
        merge_estimates(table, "serve_02", cols)


def test_the_command_line_reads_npz_and_json_and_names_the_file_on_errors(smpl, tmp_path):
    path, body = smpl
    est, rot, _, _ = _tool_output(body)
    est["pose"] = rot
    np.savez(tmp_path / "est.npz", **est)
    shared = ("focal", "princpt")  # one value for all frames: repeated in each frame's record
    records = [{k: (v if k in shared else v[i]).tolist() for k, v in est.items()} for i in range(N)]
    (tmp_path / "est.json").write_text(json.dumps(records))  # one object per frame
    npz, js = read_estimates(tmp_path / "est.npz"), read_estimates(tmp_path / "est.json")
    a, b = (convert_estimates(e, "est", body="smpl", model_file=path) for e in (npz, js))
    for k in a:
        np.testing.assert_allclose(a[k], b[k], err_msg=k)
    table = tmp_path / "det.parquet"
    _detections(table, frames=range(10, 14))
    cmd = [sys.executable, "-m", "hoi.data.hmr", str(tmp_path / "est.npz"), str(table), "--video", "serve_01"]
    run = subprocess.run(cmd + ["--body", "smpl", "--model-file", str(path)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == f"{table}: body estimates for 4 of the 4 frames of serve_01"
    assert "body_estimates" in table_metadata(table)
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)  # no pelvis source
    assert run.returncode == 2 and "est.npz: where the translation puts the pelvis depends" in run.stderr
    assert "Traceback" not in run.stderr


def _errors_base():
    return {
        "frame_id": np.arange(2),
        "pose": np.zeros((2, 24, 3)),
        "betas": np.zeros((2, 10)),
        "transl": np.array([[0, 0, 5.0]] * 2),
        "focal": np.array(1000.0),
        "princpt": np.array([320.0, 240]),
    }


@pytest.mark.parametrize(
    "change, kwargs, message",
    [
        ({"betas": None}, {}, r"t.npz: no 'betas'"),
        ({"frame_id": None}, {}, r"t.npz: no 'frame_id'"),
        ({"pose": None}, {}, r"t.npz: no 'pose', and no \['global_orient', 'body_pose'\]"),
        ({"transl": None}, {}, r"t.npz: no 'transl'"),
        ({"focal": None}, {}, r"t.npz: no focal length"),
        ({"pose": np.zeros((2, 23, 3))}, {}, r"t.npz: 'pose' must be .* J one of \(22, 24, 52, 55\), got \(2, 23, 3\)"),
        ({"pose": np.zeros((3, 24, 3))}, {}, r"'pose' must be .* N = 2 frames"),
        ({"pose": None, "global_orient": np.zeros((2, 3)), "body_pose": np.zeros((2, 20, 3))}, {}, r"'body_pose' must"),
        ({"pose": np.tile(2 * np.eye(3), (2, 24, 1, 1))}, {}, r"t.npz: 'pose': rotation matrices that are not rot"),
        ({"transl": np.zeros((2, 2))}, {}, r"'transl' must be \(N, 3\)"),
        ({"betas": np.zeros((3, 10))}, {}, r"'betas' must be \(N, nb\) or \(nb,\) with N = 2"),
        ({"frame_id": np.array([3, 3])}, {}, r"t.npz: frames \[3\] have several estimates"),
        ({"frame_id": np.array([0.5, 1])}, {}, r"'frame_id' must be \(N,\) whole numbers >= 0"),
        ({"focal": np.array(-1.0)}, {}, r"focal lengths must be positive"),
        ({"princpt": None}, {}, r"no principal point"),
        ({}, {"translation": "model"}, r"t.npz: where the translation puts the pelvis depends on the model's shape"),
        ({}, {"pred_cam": True}, r"--pred-cam but no 'pred_cam'"),
        ({"pred_cam": np.array([[0.0, 0, 0]] * 2), "img_size": np.array([640, 480])}, {"pred_cam": True}, r"scales s"),
        ({"pred_cam": np.array([[1.0, 0, 0]] * 2)}, {"pred_cam": True}, r"--pred-cam needs the image size"),
    ],
)
def test_bad_estimates_name_the_file_and_the_key(change, kwargs, message):
    est = {k: v for k, v in {**_errors_base(), **change}.items() if v is not None}
    with pytest.raises(ValueError, match=message):
        convert_estimates(est, "t.npz", **{"translation": "pelvis", **kwargs})


def test_unreadable_or_non_finite_files_are_named(tmp_path):
    np.savez(tmp_path / "nan.npz", frame_id=np.arange(2), betas=np.full((2, 10), np.nan))
    with pytest.raises(ValueError, match=r"nan.npz: 'betas' holds NaN or infinite values"):
        read_estimates(tmp_path / "nan.npz")
    (tmp_path / "bad.json").write_text("{oops")
    with pytest.raises(ValueError, match="bad.json: not a readable JSON file"):
        read_estimates(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text(json.dumps([{"frame_id": 0, "betas": [0]}, {"frame_id": 1}]))
    with pytest.raises(ValueError, match=r"list.json: frame record 1 has other keys than the first"):
        read_estimates(tmp_path / "list.json")
    (tmp_path / "est.pkl").write_bytes(b"")
    with pytest.raises(ValueError, match=r"est.pkl: unknown estimates format '.pkl'"):
        read_estimates(tmp_path / "est.pkl")
