"""The detections table (schema ``detections``, version 1): what a detector and an annotator give for each source
frame of a video. The synthetic world simulates it; the COCO importer (:mod:`hoi.data.coco`) converts a user's
export to it; the annotation and fit stages read it and nothing else of the producer.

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
correspondence         bytes               test frames: :mod:`hoi.tables.correspondence` map; empty otherwise
=====================  ==================  =====================================================================

The body estimate is optional as a whole (:data:`BODY_ESTIMATE`): a table without it starts the body refit from
the mean shape in a neutral pose facing the camera (:func:`hoi.annotate.pipeline.default_body_estimate`). The
object estimate is optional as a whole (:data:`OBJECT_ESTIMATE`): without it the object solve starts from the
clicks alone. ``correspondence`` is optional: a test frame without a map uses one rendered from its annotated
object pose (as the paper does for WildHOI-test).
"""

from __future__ import annotations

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
