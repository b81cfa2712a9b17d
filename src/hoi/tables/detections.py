"""The detections table (schema ``detections``, version 1): what a detector and an annotator give for each source
frame of a video. The synthetic world simulates it; the COCO importer (:mod:`hoi.data.coco`) converts a user's
export to it and :mod:`hoi.data.hmr` adds an HMR tool's body estimate; the annotation and fit stages read it and
nothing else of the producer.

One row per source frame (``frame_id`` indexes the decoded video, 0-based). A file may hold one video or several
(rows are selected by ``video``). Pixels are image pixels of the decoded frame (``u`` right, ``v`` down, the
centre of the top-left pixel at ``(0.5, 0.5)``); 3D estimates are in metres.

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
video, frame_id        str, int            the frame
person_box, object_box (4,) float          ``x0, y0, x1, y1`` pixels; NaN when the detector found nothing
person_mask            bytes               :func:`hoi.tables.masks.pack_mask` of the ``(H, W)`` person mask
object_mask            bytes               the same for the object
keypoints              (22, 2) float       2D body keypoints, the 22 SMPL body joints in SMPL order
keypoint_conf          (22,) float         their confidences in [0, 1] (0: not detected)
object_clicks          (C, 3) float        the annotator's part-labelled object points ``[u, v, part]``, padded
                                           with ``[nan, nan, -1]`` (parts index the template's part names)
est_betas              (nb,) float         body estimate (an HMR tool): shape ...
est_body_pose          (21, 3) float       ... SMPL-order axis-angle body pose ...
est_cam_R, est_cam_T   (3, 3), (3,)        ... body-to-camera extrinsics at the estimator's focal length ...
est_focal, est_princpt (2,), (2,)          ... and that focal length and principal point (pixels)
est_obj_R, est_obj_t   (3, 3), (3,)        object pose estimate in the camera frame (template to camera)
correspondence         bytes               the object's :mod:`hoi.tables.correspondence` map; may be empty
=====================  ==================  =====================================================================

The body estimate is optional as a whole (:data:`BODY_ESTIMATE`): a table without it starts the body refit from
the mean shape in a neutral pose facing the camera (:func:`default_body_estimate`). The
object estimate is optional as a whole (:data:`OBJECT_ESTIMATE`): without it the object solve starts from the
clicks alone. ``correspondence`` is optional: a test frame without a map uses one rendered from its annotated
object pose (as the paper does for WildHOI-test).
"""

from __future__ import annotations

import numpy as np

from hoi.tables.joints import NUM_BODY_POSE

SCHEMA, VERSION = "detections", 1

#: what every detections table has
REQUIRED = (
    "video",
    "frame_id",
    "person_box",
    "object_box",
    "person_mask",
    "object_mask",
    "keypoints",
    "keypoint_conf",
    "object_clicks",
)
#: the body estimate's fields (all or none)
BODY_ESTIMATE = ("est_betas", "est_body_pose", "est_cam_R", "est_cam_T", "est_focal", "est_princpt")
#: the object estimate's fields (all or none)
OBJECT_ESTIMATE = ("est_obj_R", "est_obj_t")


def rescale_camera(cam_T: np.ndarray, focal_from: np.ndarray, princpt: np.ndarray, K_to: np.ndarray) -> np.ndarray:
    """Move ``(T, 3)`` camera translations from an estimator's focal length to ``K_to`` keeping where the body
    origin projects (the estimator's depth is in units of its assumed focal length)."""
    f0 = focal_from[:, :1]
    z = cam_T[:, 2:] * K_to[0] / f0
    uv = cam_T[:, :2] / cam_T[:, 2:] * f0 + princpt
    return np.concatenate([(uv - K_to[2:]) / K_to[:2] * z, z], 1)


def default_body_estimate(
    person_box: np.ndarray,
    K: np.ndarray,
    num_betas: int,
    keypoints: np.ndarray | None = None,
    keypoint_conf: np.ndarray | None = None,
) -> dict:
    """The body estimate of frames without one (a detections table without an HMR tool's output): the mean shape
    in the rest pose, upright, its pelvis at the person box's centre at the depth where a 1.7 m person fills the
    box's height; ``K``'s focal length and principal point. It faces the camera (``cam_R = diag(1, -1, -1)``:
    body up is image up, the body's front towards the camera) unless the 2D keypoints say it turns its back: the
    person's left shoulder (else hip) left of its right one in the image gives ``cam_R = diag(-1, -1, 1)``.
    Frames without a finite box get the image centre at 3 m (the interaction filter drops them).

    Args:
        person_box: ``(T, 4)``; K: ``(4,)``; keypoints, keypoint_conf: ``(T, 22, 2)``, ``(T, 22)`` or None.
    Returns:
        the ``est_*`` fields, each with a leading ``T``.
    """
    box = np.asarray(person_box, dtype=np.float64).reshape(-1, 4)
    T = len(box)
    fx, fy, cx, cy = (float(k) for k in K)
    ok = np.isfinite(box).all(1) & (box[:, 3] - box[:, 1] > 1)
    u = np.where(ok, 0.5 * (box[:, 0] + box[:, 2]), cx)
    v = np.where(ok, 0.5 * (box[:, 1] + box[:, 3]), cy)
    z = np.where(ok, fy * 1.7 / np.where(ok, box[:, 3] - box[:, 1], 1.0), 3.0)
    facing = np.tile(np.diag([1.0, -1.0, -1.0]), (T, 1, 1))
    if keypoints is not None and keypoint_conf is not None:
        kp, conf = np.asarray(keypoints, np.float64), np.asarray(keypoint_conf, np.float64)
        settled = np.zeros(T, bool)
        for left, right in ((16, 17), (1, 2)):  # shoulders, then hips (SMPL order)
            seen = ~settled & (conf[:, left] > 0) & (conf[:, right] > 0)
            seen &= np.isfinite(kp[:, [left, right]]).all((1, 2))
            facing[seen & (kp[:, left, 0] < kp[:, right, 0])] = np.diag([-1.0, -1.0, 1.0])
            settled |= seen
    return {
        "est_betas": np.zeros((T, num_betas)),
        "est_body_pose": np.zeros((T, NUM_BODY_POSE, 3)),
        "est_cam_R": facing,
        "est_cam_T": np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], 1),
        "est_focal": np.tile([fx, fy], (T, 1)),
        "est_princpt": np.tile([cx, cy], (T, 1)),
    }
