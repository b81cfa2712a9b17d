import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hoi.annotate.body_fit import RefitProblem, refit_bodies, refit_body
from hoi.annotate.interaction import interaction_filter
from hoi.annotate.pipeline import check_detections
from hoi.geometry import look_at
from hoi.geometry.camera import annotation_intrinsics
from hoi.tables.annotations import box_iou
from hoi.tables.detections import rescale_camera


def test_box_iou_hand_computed_and_filter_reasons():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10], [np.nan] * 4])
    b = np.array([[5, 5, 15, 15], [20, 20, 30, 30], [0, 0, 10, 10], [0, 0, 1, 1]], dtype=float)
    np.testing.assert_allclose(box_iou(a, b), [25 / 175, 0.0, 1.0, 0.0])
    kept, reasons, iou = interaction_filter(a, b, 0.1)
    assert kept.tolist() == [True, False, True, False]
    assert reasons[1].startswith("box IoU 0.000") and reasons[3] == "no person box"
    b2 = b.copy()
    b2[0] = np.nan
    assert interaction_filter(a, b2, 0.1)[1][0] == "no object box"


def test_rescale_camera_keeps_the_body_origin_on_its_pixel():
    K = annotation_intrinsics(256, 256, 55)
    T = np.array([[0.3, -0.2, 80.0], [-1.0, 0.5, 120.0]])
    f0, pp = np.array([[5000.0, 5000.0]] * 2), np.array([[128.0, 128.0]] * 2)
    T2 = rescale_camera(T, f0, pp, K)
    uv0 = T[:, :2] / T[:, 2:] * 5000 + 128
    uv1 = T2[:, :2] / T2[:, 2:] * K[:2] + K[2:]
    np.testing.assert_allclose(uv0, uv1)
    np.testing.assert_allclose(T2[:, 2], T[:, 2] * K[0] / 5000)


def test_detection_checks_name_the_video_and_field():
    det = {
        f: np.zeros((2, 3))
        for f in (
            "person_box",
            "object_box",
            "keypoints",
            "keypoint_conf",
            "est_betas",
            "est_body_pose",
            "est_cam_R",
            "est_cam_T",
            "est_focal",
            "est_princpt",
            "est_obj_R",
            "est_obj_t",
            "object_clicks",
        )
    }
    det["person_mask"] = det["object_mask"] = [b"", b""]
    det["video"], det["frame_id"] = ["v007", "v007"], np.arange(2)
    assert check_detections(det, "v007") == [None, None]
    det["est_cam_T"] = np.array([[0, 0, 1.0], [np.nan, 0, 1]])
    det["keypoints"] = np.array([[0, 0, 1.0], [np.inf, 0, 1]])
    # a frame with non-finite detections is dropped with the first such field as its reason, the video goes on
    assert check_detections(det, "v007") == [None, "detection field 'keypoints' not finite"]
    # the body and the object estimates are optional, each as a whole
    no_estimates = {k: v for k, v in det.items() if not k.startswith("est_")}
    assert check_detections(no_estimates, "v007") == [None, "detection field 'keypoints' not finite"]
    with pytest.raises(ValueError, match=r"v007: detections have \['est_obj_R'\] but lack \['est_obj_t'\]"):
        check_detections({**no_estimates, "est_obj_R": det["est_obj_R"]}, "v007")
    del det["keypoints"]
    with pytest.raises(ValueError, match="v007: detections lack the field 'keypoints'"):
        check_detections(det, "v007")


def _synthetic_video(anny_body, rng, T: int, K: np.ndarray) -> tuple[dict, np.ndarray, np.ndarray]:
    """A video of ``T`` frames of one body seen by a camera 4.8 m away: the refit's inputs (2D keypoints with 1 px
    of noise, a perturbed estimate of shape, pose and camera), the true joints ``(T, 22, 3)`` and shape ``(6,)``."""
    betas = rng.normal(0, 0.7, 6)
    pose = np.zeros((T, 21, 3)) + rng.normal(0, 0.25, (1, 21, 3)) + np.linspace(0, 0.1, T)[:, None, None]
    eye = np.array([1.5, 0.4, 4.5])
    R = np.repeat(look_at(torch.as_tensor(eye), torch.zeros(3, dtype=torch.float64)).numpy()[None], T, 0)
    cam_T = -np.einsum("tij,j->ti", R, eye)
    with torch.no_grad():
        j = (
            anny_body(
                torch.as_tensor(np.repeat(betas[None], T, 0), dtype=torch.float32),
                torch.as_tensor(pose, dtype=torch.float32),
            )
            .joints.double()
            .numpy()
        )
    jc = j @ R.transpose(0, 2, 1) + cam_T[:, None]
    kp = jc[..., :2] / jc[..., 2:] * K[:2] + K[2:] + rng.normal(0, 1.0, (T, 22, 2))
    noise_R = np.stack([Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix() for _ in range(T)])
    inputs = {
        "keypoints": kp,
        "conf": np.full((T, 22), 0.9),
        "K": K,
        "init_betas": betas + rng.normal(0, 0.3, (T, 6)),
        "init_pose": pose + rng.normal(0, 0.12, pose.shape),
        "init_cam_R": noise_R @ R,
        "init_cam_T": cam_T * np.array([1.0, 1.0, 1.15]),
    }
    return inputs, j, betas


def test_body_refit_lowers_2d_and_3d_joint_error(anny_body):
    rng = np.random.default_rng(0)
    T = 4
    K = annotation_intrinsics(256, 256, 55)
    inputs, j, betas = _synthetic_video(anny_body, rng, T, K)
    fit = refit_body(anny_body, **inputs, steps=80)
    assert fit.residual_px.mean() < 0.5 * fit.residual_px_init.mean()
    assert fit.residual_px.mean() < 6.0
    with torch.no_grad():
        j_init = (
            anny_body(
                torch.as_tensor(np.repeat(betas[None], T, 0), dtype=torch.float32),
                torch.as_tensor(inputs["init_pose"], dtype=torch.float32),
            )
            .joints.double()
            .numpy()
        )
    err_init = np.linalg.norm(j_init - j, axis=-1).mean()
    err_fit = np.linalg.norm(fit.joints - j, axis=-1).mean()
    assert err_fit < err_init
    with pytest.raises(ValueError, match="keypoints holds NaN"):
        refit_body(anny_body, **{**inputs, "keypoints": np.full((T, 22, 2), np.nan)})


def test_batched_refit_is_bit_for_bit_each_video_alone(anny_body):
    """refit_bodies (several videos in one batch) against refit_body per video: the same fits, bit for bit,
    whatever the other videos of the batch, their order and their lengths (1 frame: no smoothness term) and
    each video's own intrinsics; the batch did fit."""
    rng = np.random.default_rng(1)
    K = annotation_intrinsics(256, 256, 55)
    videos = [_synthetic_video(anny_body, rng, T, K)[0] for T in (3, 1, 4, 3, 2)]
    videos[1]["K"] = annotation_intrinsics(320, 240, 60)  # each video its own camera
    weights = {"steps": 40, "lr": 0.03, "sigma_px": 30.0, "pose_prior": 2.0, "shape_prior": 0.5, "smooth": 5.0}
    alone = [refit_body(anny_body, **v, **weights) for v in videos]
    together = refit_bodies(anny_body, [RefitProblem(**v) for v in videos], **weights)
    order = (4, 2, 0)
    reordered = dict(zip(order, refit_bodies(anny_body, [RefitProblem(**videos[i]) for i in order], **weights)))
    assert len(together) == len(videos) and refit_bodies(anny_body, [], **weights) == []
    for i, (a, b) in enumerate(zip(alone, together)):
        for f in ("betas", "body_pose", "cam_R", "cam_T", "joints", "residual_px", "residual_px_init"):
            assert np.array_equal(getattr(b, f), getattr(a, f)), (i, f, np.abs(getattr(b, f) - getattr(a, f)).max())
            if i in reordered:
                assert np.array_equal(getattr(reordered[i], f), getattr(a, f)), (i, f)
        assert b.residual_px.mean() < 0.5 * b.residual_px_init.mean()  # the batch did fit
    broken = RefitProblem(**{**videos[2], "init_pose": videos[2]["init_pose"] * np.nan})
    with pytest.raises(ValueError, match="init_pose holds NaN"):
        refit_bodies(anny_body, [RefitProblem(**videos[0]), broken], **weights)


def test_default_body_estimate_faces_the_camera_and_fills_the_box():
    """Without an HMR estimate: the pelvis projects to the box centre, a 1.7 m person spans the box's height, the
    body's up is the image's up and its front faces the camera; frames without a box get the image centre."""
    from hoi.tables.detections import default_body_estimate

    K = np.array([500.0, 500.0, 320.0, 240.0])
    est = default_body_estimate(np.array([[100.0, 50, 200, 390], [np.nan] * 4]), K, 10)
    assert est["est_betas"].shape == (2, 10) and not est["est_body_pose"].any()
    R, T = est["est_cam_R"][0], est["est_cam_T"][0]
    uv = T[:2] / T[2] * K[:2] + K[2:]  # the pelvis (body origin) in the image
    np.testing.assert_allclose(uv, [150, 220])
    head = R @ np.array([0, 0.85, 0]) + T  # 0.85 m above the pelvis, and 0.85 m below
    feet = R @ np.array([0, -0.85, 0]) + T
    v_head, v_feet = (p[1] / p[2] * K[1] + K[3] for p in (head, feet))
    assert v_head < v_feet  # up is up
    np.testing.assert_allclose(v_feet - v_head, 340, rtol=0.01)  # fills the box (at the pelvis's depth)
    assert (R @ np.array([0, 0, 1.0]))[2] < 0  # the body's front (+z) points to the camera
    np.testing.assert_allclose(est["est_cam_T"][1], [0, 0, 3.0])  # no box: the image centre at 3 m
    np.testing.assert_allclose(est["est_focal"], [[500, 500]] * 2)


def test_default_body_estimate_turns_its_back_when_the_shoulders_say_so():
    """Left shoulder (SMPL 16) left of the right one (17) in the image: the person shows its back; the hips (1, 2)
    decide where the shoulders are not seen; the body keeps standing upright either way."""
    from hoi.tables.detections import default_body_estimate

    K = np.array([500.0, 500.0, 320.0, 240.0])
    kp, conf = np.zeros((3, 22, 2)), np.zeros((3, 22))
    kp[0, 16], kp[0, 17], conf[0, [16, 17]] = (300, 100), (340, 100), 1  # left shoulder on the image left: back
    kp[1, 16], kp[1, 17], conf[1, [16, 17]] = (340, 100), (300, 100), 1  # on the image right: front
    kp[1, 1], kp[1, 2], conf[1, [1, 2]] = (300, 200), (340, 200), 1  # hips disagree: the shoulders win
    kp[2, 1], kp[2, 2], conf[2, [1, 2]] = (300, 200), (340, 200), 1  # no shoulders: the hips say back
    boxes = np.tile([100.0, 50, 200, 390], (3, 1))
    R = default_body_estimate(boxes, K, 6, kp, conf)["est_cam_R"]
    for i, back in enumerate([True, False, True]):
        assert ((R[i] @ np.array([0, 0, 1.0]))[2] > 0) == back  # the body's front points away from the camera
        assert (R[i] @ np.array([0, 1.0, 0]))[1] < 0  # up stays up (image y points down)
        assert np.isclose(np.linalg.det(R[i]), 1)
        left = R[i] @ np.array([1.0, 0, 0])  # the body's left: image right when facing, image left from behind
        assert (left[0] < 0) == back


def test_truth_errors_add_the_annotated_objects_translation_error(anny_body):
    """The object term is the mean over the kept frames of |obj_t - obj_t_true| in cm (a naive loop), and the
    joint error is 0 for a refit equal to the truth."""
    import math

    from hoi.annotate.pipeline import truth_errors

    rng = np.random.default_rng(0)
    B = 4
    betas = np.zeros((B, anny_body.num_betas))
    pose = rng.normal(0, 0.1, (B, 21, 3))
    with torch.no_grad():
        joints = anny_body(torch.as_tensor(betas, dtype=torch.float32), torch.as_tensor(pose, dtype=torch.float32))
    kept = np.array([True, False, True, True])
    obj_t, true_t = rng.normal(size=(B, 3)), rng.normal(size=(B, 3))
    cols = {"kept": kept, "betas": betas, "body_pose": pose, "obj_t": obj_t}
    truth = {"joints_3d": joints.joints.double().numpy(), "obj_t": true_t}
    got = truth_errors(anny_body, cols, {}, truth)
    want = [math.sqrt(sum((obj_t[b, k] - true_t[b, k]) ** 2 for k in range(3))) for b in range(B) if kept[b]]
    assert got["object_translation_error_cm"] == pytest.approx(100 * sum(want) / len(want), rel=1e-12)
    assert got["joint_error_3d_cm"] == pytest.approx(0.0, abs=1e-3)
    assert "object_translation_error_cm" not in truth_errors(anny_body, cols, {}, {"joints_3d": truth["joints_3d"]})
