"""Simulated detector outputs, standing in for the networks the paper runs on Internet videos.

bigdetection (boxes), SAM (masks), ViTPose (2D keypoints), SMPLer-X (body estimate with the wrong-focal-length
camera that makes human depth unreliable), CDPN (object pose with a large depth error) and the object
correspondence maps of the frames a fit reads. Every noise level is a setting (``world.*.detector``).
"""

from __future__ import annotations

from functools import cache

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from hoi.body import SMPL_JOINT_NAMES


def noisy_mask(mask: np.ndarray, rng: np.random.Generator, max_px: int) -> np.ndarray:
    """SAM-like mask: the silhouette grown or shrunk by up to ``max_px`` pixels, with a ragged boundary."""
    m = mask.astype(np.uint8)
    if max_px <= 0 or not m.any():
        return mask.copy()
    k = int(rng.integers(0, max_px + 1))
    if k:
        kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
        m = cv2.dilate(m, kernel) if rng.random() < 0.5 else cv2.erode(m, kernel)
    edge = cv2.morphologyEx(m, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)).astype(bool)
    flip = edge & (rng.random(m.shape) < 0.3)
    return np.where(flip, 1 - m, m).astype(bool)


def box_from_mask(mask: np.ndarray, rng: np.random.Generator, jitter: float) -> np.ndarray:
    """``(4,)`` box ``(x0, y0, x1, y1)`` in pixels around the mask, jittered by ``jitter`` of its size; NaN if empty."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return np.full(4, np.nan)
    box = np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)
    size = np.array([box[2] - box[0], box[3] - box[1]] * 2)
    return box + rng.normal(0, jitter, 4) * size


def simulate_keypoints(
    uv: np.ndarray, z: np.ndarray, depth: np.ndarray, rng: np.random.Generator, settings: dict
) -> tuple[np.ndarray, np.ndarray]:
    """ViTPose-like 2D keypoints.

    Args:
        uv: ``(J, 2)`` true projections; z: ``(J,)`` their camera depths; depth: ``(H, W)`` rendered depth.
    Returns:
        ``(J, 2)`` noisy pixels and ``(J,)`` confidences: high when visible, low when occluded (the rendered
        surface is in front of the joint by > 8 cm), 0 when outside the image or dropped out.
    """
    H, W = depth.shape
    J = len(uv)
    out, conf = np.empty((J, 2)), np.empty(J)
    for j in range(J):  # J = 22: tiny loop
        u, v = uv[j]
        inside = 0 <= u < W and 0 <= v < H and z[j] > 0
        occluded = inside and depth[int(v), int(u)] < z[j] - 0.08
        sigma = settings["keypoint_occluded_px"] if occluded else settings["keypoint_px"]
        out[j] = uv[j] + rng.normal(0, sigma, 2)
        conf[j] = 0.0 if not inside else (rng.uniform(0.2, 0.5) if occluded else rng.uniform(0.75, 1.0))
    drop = rng.random(J) < settings["keypoint_dropout"]
    conf[drop] = 0.0
    return out, conf


@cache
def _twins() -> tuple[int, ...]:
    names = list(SMPL_JOINT_NAMES)
    twin = lambda n: "r_" + n[2:] if n.startswith("l_") else ("l_" + n[2:] if n.startswith("r_") else n)  # noqa: E731
    return tuple(names.index(twin(n)) for n in names)


def left_right_swap() -> np.ndarray:
    """``(22,)`` the index of each body joint's mirror twin (``l_*`` and ``r_*`` swapped; the others kept)."""
    return np.array(_twins())


def invert_keypoints(
    kp: np.ndarray, conf: np.ndarray, rng: np.random.Generator, rate: float
) -> tuple[np.ndarray, np.ndarray]:
    """A pose detector's inversion errors: each left/right pair of body joints swapped with probability ``rate``
    (``(J, 2)`` keypoints and ``(J,)`` confidences, J = 22; no draw when ``rate`` is 0)."""
    if rate <= 0:
        return kp, conf
    idx = left_right_swap()
    out = np.arange(len(idx))
    for j in np.flatnonzero(idx > np.arange(len(idx))):  # each pair once, from its left joint
        if rng.random() < rate:
            out[j], out[idx[j]] = idx[j], j
    return kp[out], conf[out]


def random_rotation(rng: np.random.Generator, sigma_rad: float) -> np.ndarray:
    """A rotation by a Gaussian rotation vector of per-axis std ``sigma_rad``: ``(3, 3)``."""
    return Rotation.from_rotvec(rng.normal(0, sigma_rad, 3)).as_matrix()


def simulate_body_estimate(betas, body_pose, cam_R, cam_T, pelvis_cam_uv, K, rng, settings) -> dict:
    """SMPLer-X-like body estimate: noisy shape/pose, a slightly wrong camera rotation, and a camera
    translation computed with an assumed focal length (``body_focal_px``) times a log-normal depth error, with
    x/y chosen so the pelvis still projects where it should.

    Returns a dict: betas, body_pose (21, 3), cam_R (3, 3), cam_T (3,), focal (2,), princpt (2,).
    """
    fx, fy, cx, cy = K
    f_est = settings["body_focal_px"]
    z_true = cam_T[2]
    z = z_true * f_est / fx * float(np.exp(rng.normal(0, settings["body_depth_log_std"])))
    u, v = pelvis_cam_uv
    T = np.array([(u - cx) / f_est * z, (v - cy) / f_est * z, z])
    return {
        "betas": betas + rng.normal(0, settings["body_beta"], betas.shape),
        "body_pose": body_pose + rng.normal(0, settings["body_pose_rad"], body_pose.shape),
        "cam_R": random_rotation(rng, np.radians(settings["body_rot_deg"])) @ cam_R,
        "cam_T": T,
        "focal": np.array([f_est, f_est]),
        "princpt": np.array([cx, cy]),
    }


def simulate_object_estimate(R_cam: np.ndarray, t_cam: np.ndarray, K, rng, settings) -> tuple[np.ndarray, np.ndarray]:
    """CDPN-like object pose in the camera frame: rotation noise and a large log-normal depth error, the
    projected centre kept within ``object_pixel_px``. Returns ``(R (3, 3), t (3,))``."""
    fx, fy, cx, cy = K
    R = random_rotation(rng, np.radians(settings["object_rot_deg"])) @ R_cam
    z = t_cam[2] * float(np.exp(rng.normal(0, settings["object_depth_log_std"])))
    u = fx * t_cam[0] / t_cam[2] + cx + rng.normal(0, settings["object_pixel_px"])
    v = fy * t_cam[1] / t_cam[2] + cy + rng.normal(0, settings["object_pixel_px"])
    return R, np.array([(u - cx) / fx * z, (v - cy) / fy * z, z])
