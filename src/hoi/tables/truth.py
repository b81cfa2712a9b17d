"""The truth table (schema ``truth``, version 1): the true body, camera and object of each source frame, where a
source has them (the synthetic world; a release's test annotations). The metrics read it, and the synthetic-only
oracles of the prior diagnosis (the true layout, the true archetype); no model-building job reads a test video's
truth.

One row per source frame; frames of reference as in ``docs/conventions.md`` (body frame, ``X_cam = cam_R @ X +
cam_T``, object ``X = obj_scale * V @ obj_R.T + obj_t``).

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
video, frame_id        str, int            the frame
timestamp              float               seconds
split                  str                 ``train`` or ``test``
interacting            bool                the person holds or uses the object in this frame
contact                bool                ... and touches it
archetype              str                 the synthetic interaction archetype ("" for real data)
betas, body_pose       (nb,), (21, 3)      the true body
cam_R, cam_T, K        (3, 3), (3,), (4,)  the true camera (``K = fx, fy, cx, cy``)
obj_R, obj_t           (3, 3), (3,)        the object relative to the body
obj_scale              float               the object's scale against its template
obj_articulation       (A,)                the template's articulation parameters (sorted names; ``[0]`` if none)
joints_3d              (22, 3)             the 22 body joints, body frame
obj_kps_3d             (K, 3)              the object keypoints, body frame
kps_2d                 (22 + K, 2)         their projections, pixels
width, height          int                 image size
visible_object_px      int                 the object's visible pixels
=====================  ==================  =====================================================================
"""

from __future__ import annotations

SCHEMA, VERSION = "truth", 1
