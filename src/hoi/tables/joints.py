"""The body joints of the contracts: the 22 SMPL body joints in SMPL order, which the detections' 2D keypoints, the
annotations, the truth and every 2.5D item (``22 + K`` rays) share, whatever the body model (torch-free; the
body models in :mod:`hoi.body` follow it)."""

from __future__ import annotations

__all__ = ["NUM_BODY_POSE", "NUM_JOINTS", "SMPL_JOINT_NAMES", "SMPL_PARENTS"]

#: The 22 SMPL body joints, in SMPL order.
SMPL_JOINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "l_hip",
    "r_hip",
    "spine1",
    "l_knee",
    "r_knee",
    "spine2",
    "l_ankle",
    "r_ankle",
    "spine3",
    "l_foot",
    "r_foot",
    "neck",
    "l_collar",
    "r_collar",
    "head",
    "l_shoulder",
    "r_shoulder",
    "l_elbow",
    "r_elbow",
    "l_wrist",
    "r_wrist",
)
#: Parent of each joint in the SMPL kinematic tree (-1 for the pelvis).
SMPL_PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
#: the body joints of every table and 2.5D item (``len(SMPL_JOINT_NAMES)``)
NUM_JOINTS = len(SMPL_JOINT_NAMES)
#: axis-angle joints of a body pose (every joint but the pelvis, whose rotation is the global one)
NUM_BODY_POSE = NUM_JOINTS - 1
