"""The annotation of one video, in the paper's order: interaction filter, body refit, object 6D pose from
part-labelled clicks, then the 2D human-object keypoints and their 2.5D items (``table`` documents the output).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import torch

from hoi.annotate.body_fit import BodyFit, RefitProblem, refit_bodies, refit_body
from hoi.annotate.interaction import interaction_filter
from hoi.body import SMPL_JOINT_NAMES, BodyModel
from hoi.geometry import pixels_to_25d
from hoi.geometry.camera import annotation_intrinsics
from hoi.io import write_table
from hoi.objects import ObjectTemplate, load_template
from hoi.objpose.clicks import solve_object_poses
from hoi.objpose.protocol import ClickProtocol
from hoi.tables import detections as det_table
from hoi.tables import select_rows
from hoi.tables.annotations import REQUIRED_COLUMNS, SCHEMA, VERSION
from hoi.tables.detections import default_body_estimate, rescale_camera
from hoi.tables.frames import read_frames
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

log = logging.getLogger(__name__)


def check_detections(det: dict, video: str) -> list[str | None]:
    """Every needed field present (else ValueError naming the video and the field; an optional estimate is all of
    its fields or none); per frame, the reason it cannot be annotated (the first field holding NaN or infinite
    values), or None.

    A frame with non-finite detections is dropped from the annotation with that reason (one bad frame does not
    sink its video); a missing field is a broken table and fails the video.
    """

    for f in det_table.REQUIRED:
        if f not in det:
            raise ValueError(f"{video}: detections lack the field {f!r}")
    for group in (det_table.BODY_ESTIMATE, det_table.OBJECT_ESTIMATE):
        have = [f for f in group if f in det]
        if have and len(have) != len(group):
            raise ValueError(f"{video}: detections have {have} but lack {[f for f in group if f not in have]}")
    n = len(np.asarray(det["keypoints"]))
    bad: list[str | None] = [None] * n
    for f in _FINITE_FIELDS:
        if f not in det:
            continue
        a = np.asarray(det[f], dtype=np.float64)
        rows = np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).all(1))
        for r in rows:
            bad[int(r)] = bad[int(r)] or f"detection field {f!r} not finite"
    return bad


#: the detection fields that must be finite on a frame that is annotated (:func:`check_detections`)
_FINITE_FIELDS = (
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
)


def _finite_rows(values, bad) -> np.ndarray:
    """The field with the dropped frames' rows replaced by a finite stand-in (their first good row, or zeros):
    those frames are not annotated, and no NaN reaches a batched computation."""
    a = np.array(values, dtype=np.float64)
    good = [i for i, b in enumerate(bad) if b is None]
    fill = a[good[0]] if good else np.zeros(a.shape[1:])
    for i, b in enumerate(bad):
        if b is not None:
            a[i] = fill
    return a


@dataclass
class PreparedVideo:
    """A video ready for its body refit: the checked detections, the filter's verdict per frame, the table's
    columns before annotation and the annotation camera (:func:`prepare_video`); :func:`finish_video` completes it."""

    video: str
    split: str
    det: dict
    template: ObjectTemplate
    settings: dict
    K: np.ndarray  # (4,) annotation intrinsics
    image_size: tuple[int, int]
    object_init: bool
    kept: np.ndarray  # (n,) bool
    reasons: list
    clicks: np.ndarray  # (n, M, 3)
    cols: dict
    seconds: float  # spent so far

    @property
    def idx(self) -> np.ndarray:
        """The frames the filter kept (the rows the refit and the object pose fit)."""
        return np.flatnonzero(self.kept)

    def refit_problem(self) -> RefitProblem | None:
        """The body refit's inputs on the kept frames (None where no frame is kept)."""
        idx, det = self.idx, self.det
        if not len(idx):
            return None
        cam_T0 = rescale_camera(
            np.asarray(det["est_cam_T"])[idx],
            np.asarray(det["est_focal"])[idx],
            np.asarray(det["est_princpt"])[idx],
            self.K,
        )
        return RefitProblem(
            self.cols["keypoints"][idx],
            self.cols["keypoint_conf"][idx],
            self.K,
            np.asarray(det["est_betas"])[idx],
            np.asarray(det["est_body_pose"])[idx],
            np.asarray(det["est_cam_R"])[idx],
            cam_T0,
        )


def refit_weights(settings: dict) -> dict:
    """The body refit's keyword arguments from a video's annotate settings (``settings["body"]``)."""
    b = settings["body"]
    return {k: b[k] for k in ("steps", "lr", "sigma_px", "pose_prior", "shape_prior", "smooth")}


def prepare_video(
    video: str, split: str, frames: dict, det: dict, template: ObjectTemplate, body: BodyModel, settings: dict
) -> PreparedVideo:
    """Everything before a video's body refit: the detections checked, the interaction filter and the click count
    applied, the table's columns laid out (:func:`annotate_video`'s arguments)."""
    t0 = time.perf_counter()
    bad = check_detections(det, video)
    if any(bad):
        log.warning("%s: %d frames with non-finite detections are dropped", video, sum(b is not None for b in bad))
        det = {k: _finite_rows(v, bad) if k in _FINITE_FIELDS else v for k, v in det.items()}
    n = len(frames["frame_id"])
    W, H = int(frames["width"][0]), int(frames["height"][0])
    K = annotation_intrinsics(W, H, settings["fov_deg"], settings.get("cameras", {}).get(video))  # manifest's, or fov
    if det_table.BODY_ESTIMATE[0] not in det:  # no HMR output: start from the mean shape facing the camera
        det = {
            **det,
            **default_body_estimate(det["person_box"], K, body.num_betas, det["keypoints"], det["keypoint_conf"]),
        }
    object_init = det_table.OBJECT_ESTIMATE[0] in det  # else the solver starts from the clicks alone
    given = settings.get("object_pose", "clicks") == "given"
    if given and not object_init:
        raise ValueError(f"{video}: object_pose 'given' needs the detections' est_obj_R / est_obj_t (the loop's poses)")
    kept, reasons, iou = interaction_filter(det["person_box"], det["object_box"], settings["iou_threshold"])
    for i, why in enumerate(bad):
        if why is not None:
            kept[i], reasons[i] = False, why
    clicks = np.asarray(det["object_clicks"], dtype=np.float64)
    n_clicks = np.isfinite(clicks[:, :, 0]).sum(1)
    for i in range(n):
        if kept[i] and not given and n_clicks[i] < settings["object"]["min_clicks"]:
            kept[i], reasons[i] = False, f"{n_clicks[i]} object clicks < {settings['object']['min_clicks']}"
        for which in ("person", "object"):  # an export without segmentations: the occlusion maps need both masks
            if kept[i] and not len(det[f"{which}_mask"][i]):
                kept[i], reasons[i] = False, f"no {which} mask"
    cols = _unannotated_columns(video, split, frames, det, iou, K, template)
    return PreparedVideo(
        video,
        split,
        det,
        template,
        settings,
        K,
        (W, H),
        object_init,
        kept,
        reasons,
        clicks,
        cols,
        time.perf_counter() - t0,
    )


def finish_video(prep: PreparedVideo, fit: BodyFit | None) -> tuple[dict, dict]:
    """A prepared video annotated with its body refit (``fit``, on its kept frames; None where none is kept):
    the object pose from the clicks, the 2D human-object keypoints and their 2.5D items. Returns
    :func:`annotate_video`'s ``(columns, summary)``."""
    t0 = time.perf_counter()
    kept, reasons, cols, idx = prep.kept, prep.reasons, prep.cols, prep.idx
    summary = {"frames": len(kept), "kept": int(len(idx))}
    if len(idx):
        behind, fitted = _annotate_frames(
            idx,
            cols,
            prep.det,
            prep.clicks,
            prep.K,
            prep.image_size,
            prep.template,
            prep.settings,
            prep.object_init,
            fit,
        )
        for j in idx[behind]:
            kept[j], reasons[j] = False, "a keypoint is behind the camera after the fit"
        summary.update(fitted)
    cols["kept"] = kept
    cols["drop_reason"] = reasons
    missing = set(REQUIRED_COLUMNS) - set(cols)
    assert not missing, missing
    summary["seconds"] = prep.seconds + time.perf_counter() - t0
    summary["kept"] = int(kept.sum())
    return cols, summary


def annotate_video(
    video: str, split: str, frames: dict, det: dict, template: ObjectTemplate, body: BodyModel, settings: dict
) -> tuple[dict, dict]:
    """Annotate the sampled frames of one video.

    Args:
        frames: the frames table columns (``frame_id``, ``timestamp``, ``width``, ``height``).
        det: detection columns for the same frames, in the same order (:mod:`hoi.tables.detections`).
        settings: ``iou_threshold``, ``fov_deg``, ``body`` (refit options), ``object`` (solver options) and,
            optionally, ``cameras`` (``{video: camera}``, the manifest's own: :meth:`hoi.tables.Manifest.cameras`).
    Returns:
        ``(columns, summary)``: the annotation table columns (one row per frame) and figures for the log.
    """
    prep = prepare_video(video, split, frames, det, template, body, settings)
    return finish_video(prep, refit_prepared(body, [prep])[0])


def refit_prepared(body: BodyModel, preps: list[PreparedVideo], batched: bool = False) -> list[BodyFit | None]:
    """The body refit of each prepared video's kept frames (None where none is kept): one :func:`refit_body` per
    video, or with ``batched`` one :func:`refit_bodies` for all of them (the same settings' weights; the same fits,
    bit for bit, see :mod:`hoi.annotate.body_fit`). Each video's share of the time is added to its ``seconds``."""
    t0 = time.perf_counter()
    problems = [p.refit_problem() for p in preps]
    todo = [i for i, q in enumerate(problems) if q is not None]
    fits: list[BodyFit | None] = [None] * len(preps)
    if batched and todo:
        weights = refit_weights(preps[todo[0]].settings)
        if any(refit_weights(preps[i].settings) != weights for i in todo):
            raise ValueError("videos refit in one batch must share the body refit settings")
        for i, fit in zip(todo, refit_bodies(body, [problems[i] for i in todo], **weights)):
            fits[i] = fit
    else:
        for i in todo:
            fits[i] = refit_body(body, **problems[i].arguments(), **refit_weights(preps[i].settings))
    share = (time.perf_counter() - t0) / max(1, sum(len(p.idx) for p in preps))
    for p in preps:
        p.seconds += share * len(p.idx)
    return fits


def _unannotated_columns(video, split, frames: dict, det: dict, iou, K, template: ObjectTemplate) -> dict:
    """A video's annotation table before any frame is annotated: the detections' columns, and NaN where the body
    refit, the object pose and the 2D / 2.5D keypoints go."""
    n = len(frames["frame_id"])
    W, H = int(frames["width"][0]), int(frames["height"][0])
    nb = np.asarray(det["est_betas"]).shape[1]
    nk = NUM_JOINTS + template.num_keypoints
    return {
        "video": [video] * n,
        "frame_id": np.asarray(frames["frame_id"], np.int64),
        "timestamp": np.asarray(frames["timestamp"], np.float64),
        "split": [split] * n,
        "width": np.full(n, W),
        "height": np.full(n, H),
        "person_box": np.asarray(det["person_box"], np.float64),
        "object_box": np.asarray(det["object_box"], np.float64),
        "box_iou": iou,
        "person_mask": list(det["person_mask"]),
        "object_mask": list(det["object_mask"]),
        "keypoints": np.asarray(det["keypoints"], np.float64),
        "keypoint_conf": np.asarray(det["keypoint_conf"], np.float64),
        "betas": np.full((n, nb), np.nan),
        "body_pose": np.full((n, NUM_BODY_POSE, 3), np.nan),
        "cam_R": np.full((n, 3, 3), np.nan),
        "cam_T": np.full((n, 3), np.nan),
        "K": np.tile(K, (n, 1)),
        "obj_R": np.full((n, 3, 3), np.nan),
        "obj_t": np.full((n, 3), np.nan),
        "obj_scale": np.ones(n),
        "obj_articulation": np.zeros((n, max(1, len(template.articulation)))),
        "hoi_kps_2d": np.full((n, nk, 2), np.nan),
        "x25d": np.full((n, nk + 1, 3), np.nan),
        "body_residual_px": np.full(n, np.nan),
        "body_residual_px_init": np.full(n, np.nan),
        "object_residual_px": np.full(n, np.nan),
    }


def _annotate_frames(idx, cols: dict, det: dict, clicks, K, image_size, template, settings, object_init, fit: BodyFit):
    """Annotate the kept rows ``idx`` in place in ``cols`` with their body refit ``fit``: the object pose from the
    clicks, the 2D human-object keypoints and their 2.5D items. Returns which of them have a keypoint behind the
    camera after the fit, and the residual figures for the summary."""
    o = settings["object"]
    if settings.get("object_pose", "clicks") == "given":  # the poses are the loop's (hoi.loop): taken as they are
        R_cam, t_cam = np.asarray(det["est_obj_R"])[idx], np.asarray(det["est_obj_t"])[idx]
        obj_residual = np.full(len(idx), np.nan)
    else:
        protocol = ClickProtocol.from_settings(settings.get("clicks"))
        R_cam, t_cam, obj_residual = _solved_object_poses(
            idx, det, clicks, K, image_size, template, o, object_init, protocol
        )
    R_rel = fit.cam_R.transpose(0, 2, 1) @ R_cam
    t_rel = np.einsum("tji,tj->ti", fit.cam_R, t_cam - fit.cam_T)
    obj_kps = template.keypoints[None] @ R_rel.transpose(0, 2, 1) + t_rel[:, None]
    pts = np.concatenate([fit.joints, obj_kps], 1)  # (T, nk, 3) body frame
    cam_pts = pts @ fit.cam_R.transpose(0, 2, 1) + fit.cam_T[:, None]
    uv = cam_pts[..., :2] / cam_pts[..., 2:] * K[:2] + K[2:]
    x25d = pixels_to_25d(
        torch.as_tensor(uv), torch.as_tensor(K), torch.as_tensor(fit.cam_R), torch.as_tensor(fit.cam_T)
    ).numpy()
    cols["betas"][:] = fit.betas
    for k, v in (
        ("body_pose", fit.body_pose),
        ("cam_R", fit.cam_R),
        ("cam_T", fit.cam_T),
        ("obj_R", R_rel),
        ("obj_t", t_rel),
        ("hoi_kps_2d", uv),
        ("x25d", x25d),
        ("body_residual_px", fit.residual_px),
        ("body_residual_px_init", fit.residual_px_init),
        ("object_residual_px", obj_residual),
    ):
        cols[k][idx] = v
    residuals = {
        "body_residual_px": float(np.mean(fit.residual_px)),
        "body_residual_px_init": float(np.mean(fit.residual_px_init)),
        "object_residual_px": float(np.nanmean(obj_residual)) if np.isfinite(obj_residual).any() else float("nan"),
    }
    return cam_pts[..., 2].min(1) <= 0, residuals


def _solved_object_poses(idx, det, clicks, K, image_size, template, o: dict, object_init: bool, protocol=None):
    """The kept rows' camera-frame object poses from their clicks (:func:`hoi.objpose.clicks.solve_object_poses`,
    from the detections' object estimate where there is one; ``protocol``: what the clicks are,
    :class:`hoi.objpose.protocol.ClickProtocol`): ``(R (n, 3, 3), t (n, 3), residual_px (n,))``."""
    obj = solve_object_poses(
        clicks[idx],
        template,
        np.tile(K, (len(idx), 1)),
        np.asarray(det["est_obj_R"])[idx] if object_init else None,
        np.asarray(det["est_obj_t"])[idx] if object_init else None,
        np.ones(len(idx)),
        smooth_weight=o["smooth_weight"],
        iters=o["iters"],
        n_restarts=o["n_restarts"],
        min_clicks=o["min_clicks"],
        image_size=image_size,
        protocol=protocol,
    )
    return np.asarray(obj.R), np.asarray(obj.t), np.asarray(obj.residual_px)


#: Ground-truth columns the annotation's synthetic-world check reads (:func:`truth_errors`).
TRUTH_COLUMNS = ("video", "frame_id", "joints_3d", "obj_t")


def truth_errors(body: BodyModel, cols: dict, det: dict, truth: dict) -> dict:
    """Where the dataset has truth: 3D joint error (cm, body frame) of the refit and, where the detections hold a body
    estimate, of that estimate against the truth; and the annotated object's translation error relative to the
    body (cm, ``|obj_t - obj_t_true|``, as the fits are scored), over the kept frames."""
    kept = cols["kept"]
    if not kept.any():
        return {}
    with torch.no_grad():
        est = None
        if "est_betas" in det:
            est = body(
                torch.as_tensor(np.asarray(det["est_betas"])[kept], dtype=body.dtype),
                torch.as_tensor(np.asarray(det["est_body_pose"])[kept], dtype=body.dtype),
                with_vertices=False,
            )
        fit = body(
            torch.as_tensor(cols["betas"][kept], dtype=body.dtype),
            torch.as_tensor(cols["body_pose"][kept], dtype=body.dtype),
            with_vertices=False,
        )
    gt = np.asarray(truth["joints_3d"])[kept]
    err = lambda j: float(100 * np.linalg.norm(j.double().numpy() - gt, axis=-1).mean())  # noqa: E731
    out = {"joint_error_3d_cm": err(fit.joints)} | ({} if est is None else {"joint_error_3d_cm_init": err(est.joints)})
    if "obj_t" in truth:
        diff = np.asarray(cols["obj_t"], np.float64)[kept] - np.asarray(truth["obj_t"], np.float64)[kept]
        out["object_translation_error_cm"] = float(100 * np.linalg.norm(diff, axis=-1).mean())
    return out


def prepare_video_files(
    category: str,
    video: str,
    frames_path,
    split: str,
    settings: dict,
    body: BodyModel,
    detections: dict,
    where: str = "detections",
) -> tuple[PreparedVideo, dict]:
    """Read a video's frames table and select its detections' rows, then :func:`prepare_video`. Returns the prepared
    video and its detections' rows (``detections``: the video's rows of its detections table, any frame order;
    ``where`` names the detections file in errors)."""
    fr = read_frames(frames_path)
    frames = {"frame_id": fr.frame_id, "timestamp": fr.timestamp, "width": fr.width, "height": fr.height}
    det = select_rows(detections, video, fr.frame_id, where)
    return prepare_video(video, split, frames, det, load_template(category), body, settings), det


def finish_video_files(
    category: str,
    prep: PreparedVideo,
    det: dict,
    fit: BodyFit | None,
    out_path,
    body: BodyModel,
    truth: dict | None = None,
) -> dict:
    """:func:`finish_video`, the truth's errors where there is truth (``truth``: the video's rows of its truth
    table), and the annotation table written to ``out_path``; returns the summary. ``det`` is the video's rows of
    its detections as read (:func:`prepare_video_files` returns them), for the truth's errors of the detector's
    estimate; ``prep.det`` holds them checked, with dropped frames' rows filled."""
    cols, summary = finish_video(prep, fit)
    if truth is not None:
        rows = select_rows(truth, prep.video, np.asarray(cols["frame_id"]), f"truth of {prep.video}")
        summary.update(truth_errors(body, cols, det, rows))
    meta = {
        "category": category,
        "video": prep.video,
        "split": prep.split,
        "body": body.kind,
        "keypoint_names": [f"joint:{j}" for j in SMPL_JOINT_NAMES] + list(prep.template.keypoint_names),
        "settings": prep.settings,
    }
    write_table(out_path, cols, SCHEMA, VERSION, meta)
    log.info("%s/%s: %s", category, prep.video, summary)
    return summary


def annotate_video_files(
    category: str,
    video: str,
    frames_path,
    split: str,
    out_path,
    settings: dict,
    body: BodyModel,
    detections: dict,
    truth: dict | None = None,
    where: str = "detections",
) -> dict:
    """Annotate one video from its frames table and its detections' rows, write ``out_path``; returns the summary.

    ``detections`` / ``truth``: the video's rows of its detections and truth tables (:mod:`hoi.tables`), any
    frame order; ``where`` names the detections file in errors.
    """
    prep, det = prepare_video_files(category, video, frames_path, split, settings, body, detections, where)
    return finish_video_files(category, prep, det, refit_prepared(body, [prep])[0], out_path, body, truth)
