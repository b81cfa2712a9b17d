"""Exactly observed synthetic fitting problems (for tests and benchmarks)."""

from __future__ import annotations

import math

import numpy as np
import torch

from hoi.fit.optimize import FitInputs
from hoi.geometry import axis_angle_to_matrix, project
from hoi.render import rasterize
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS


def exact_observations(body, template, B: int = 2, seed: int = 0) -> tuple[FitInputs, dict]:
    """:class:`FitInputs` of ``B`` known scenes observed exactly (keypoints, correspondences and masks of the
    truth, estimates equal to the truth), and the true parameters (body frame): for tests and benchmarks."""
    rng = np.random.default_rng(seed)
    W = H = 160
    K = np.tile([200.0, 200.0, 80.0, 80.0], (B, 1))
    betas = rng.normal(0, 0.3, (B, body.num_betas))
    pose = rng.normal(0, 0.1, (B, NUM_BODY_POSE, 3))
    cam_R = axis_angle_to_matrix(torch.as_tensor(rng.normal(0, 0.2, (B, 3)) + [0, math.pi, 0])).numpy()
    cam_T = np.array([[0.05, 0.1, 4.0], [-0.1, 0.0, 4.5]])[np.arange(B) % 2]
    R_rel = axis_angle_to_matrix(torch.as_tensor(rng.normal(0, 0.5, (B, 3)))).numpy()
    t_rel = np.array([[0.3, 0.1, 0.3], [-0.3, 0.0, 0.35]])[np.arange(B) % 2]
    with torch.no_grad():
        out = body(torch.as_tensor(betas, dtype=body.dtype), torch.as_tensor(pose, dtype=body.dtype))
    joints, verts = out.joints.double().numpy(), out.vertices.double().numpy()
    R_c = cam_R @ R_rel
    t_c = np.einsum("bij,bj->bi", cam_R, t_rel) + cam_T
    kp = project(torch.as_tensor(joints @ cam_R.transpose(0, 2, 1) + cam_T[:, None]), torch.as_tensor(K)).numpy()
    V = template.vertices
    idx = rng.choice(len(V), 120, replace=False)
    px = project(torch.as_tensor(V[idx] @ R_c.transpose(0, 2, 1) + t_c[:, None]), torch.as_tensor(K)).numpy()
    pm, om = [], []
    for b in range(B):
        vb = verts[b] @ cam_R[b].T + cam_T[b]
        vo = (V @ R_rel[b].T + t_rel[b]) @ cam_R[b].T + cam_T[b]
        fr = rasterize([(vb, body.faces.numpy()), (vo, template.faces)], *K[b], W, H)
        pm.append(fr.mask(0))
        om.append(fr.mask(1))
    inp = FitInputs(
        video=["v"] * B,
        frame_id=np.arange(B),
        K=K,
        width=W,
        height=H,
        keypoints=kp,
        keypoint_conf=np.ones((B, NUM_JOINTS)),
        person_mask=np.stack(pm),
        object_mask=np.stack(om),
        corr_pixels=px,
        corr_coords=np.tile(V[idx], (B, 1, 1)),
        corr_weights=np.ones((B, 120)),
        init_betas=betas,
        init_body_pose=pose,
        init_cam_R=cam_R,
        init_cam_T=cam_T,
        init_obj_R=R_c,
        init_obj_t=t_c,
    )
    return inp, dict(betas=betas, body_pose=pose, cam_R=cam_R, cam_T=cam_T, obj_R=R_rel, obj_t=t_rel)
