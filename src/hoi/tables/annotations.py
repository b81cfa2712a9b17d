"""The annotation table: ``annotations/{category}/{video}.parquet`` (schema ``annotations``, version 1).

One row per sampled frame, kept or not (``kept`` and ``drop_reason`` say why a frame was dropped). Frames of
reference follow docs/conventions.md: body params in the body frame, ``X_cam = cam_R @ X + cam_T``, the object in
the body frame ``X = obj_scale * V @ obj_R.T + obj_t``; ``x25d`` is the 2.5D item of the 22 joints and the
object keypoints.

Columns (``n_kp = 22 + K`` keypoints, ``nb`` shape parameters, ``A`` articulation parameters, at least 1):

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
video, frame_id        str, int            the frame (frame_id indexes the source video)
timestamp              float               seconds
split                  str                 ``train`` or ``test``
kept                   bool                passed the interaction filter (and every later check)
drop_reason            str                 empty when kept, else e.g. ``no object box``, ``box IoU 0.02 < 0.1``
width, height          int                 image size
person_box, object_box (4,)                ``x0, y0, x1, y1`` pixels (NaN when missing)
box_iou                float               IoU of the two boxes
person_mask, object_mask  bytes            packed (H, W) masks (:func:`hoi.tables.pack_mask`)
keypoints, keypoint_conf  (22, 2), (22,)   2D body keypoints and confidences (the detector's)
betas                  (nb,)               body shape (shared by the video's frames)
body_pose              (21, 3)             SMPL-order axis-angle
cam_R, cam_T, K        (3, 3), (3,), (4,)  body-to-camera extrinsics and intrinsics (fx, fy, cx, cy)
obj_R, obj_t, obj_scale  (3, 3), (3,), ()  object pose relative to the body and relative scale
obj_articulation       (A,)                e.g. the bicycle's steering angle
hoi_kps_2d             (n_kp, 2)           projected joints and object keypoints
x25d                   (n_kp + 1, 3)       the 2.5D item
body_residual_px       float               mean confidence-weighted 2D joint error after the refit
body_residual_px_init  float               the same for the detector's estimate
object_residual_px     float               mean click reprojection error after the object solve (NaN if none)
=====================  ==================  =====================================================================
"""

from __future__ import annotations

import numpy as np

SCHEMA, VERSION = "annotations", 1

REQUIRED_COLUMNS = (
    "video",
    "frame_id",
    "timestamp",
    "split",
    "kept",
    "drop_reason",
    "width",
    "height",
    "person_box",
    "object_box",
    "box_iou",
    "person_mask",
    "object_mask",
    "keypoints",
    "keypoint_conf",
    "betas",
    "body_pose",
    "cam_R",
    "cam_T",
    "K",
    "obj_R",
    "obj_t",
    "obj_scale",
    "obj_articulation",
    "hoi_kps_2d",
    "x25d",
    "body_residual_px",
    "body_residual_px_init",
    "object_residual_px",
)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of paired boxes ``(N, 4), (N, 4) -> (N,)`` (``x0, y0, x1, y1``); NaN boxes give 0."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    ix = np.clip(np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0, None)
    iy = np.clip(np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0, None)
    inter = ix * iy
    area = lambda x: np.clip(x[:, 2] - x[:, 0], 0, None) * np.clip(x[:, 3] - x[:, 1], 0, None)  # noqa: E731
    union = area(a) + area(b) - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(iou, nan=0.0)
