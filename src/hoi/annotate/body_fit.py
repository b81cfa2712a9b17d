"""Step 2 of the annotation: refit the body estimate to the 2D keypoints (paper: "We further tune the SMPL
parameters predicted by SMPLer-X using reprojection loss").

Per video, batched over its frames: one shape shared by the video, per-frame pose and camera (the camera pose
is the body's global pose, docs/conventions.md: ``X_cam = cam_R @ X + cam_T``). The loss is the confidence-weighted
Geman-McClure reprojection error of the 22 joints, a pose prior pulling towards the estimate, a shape prior,
and temporal smoothness of pose and camera between consecutive frames.

:func:`refit_body` fits one video; :func:`refit_bodies` fits several in one batch (``annotate.refit_batch_frames``):
the loss is the sum of the videos' own losses and Adam's update is elementwise, so each video follows the same
optimisation as alone, but one body forward and backward per step serves all of them (a video of a few frames
is overhead-bound: about 5x fewer seconds per video on this CPU). The two agree to float32 rounding, not bit for
bit (the batched kernels round differently), so the default stays one video at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch

from hoi.body import BodyModel
from hoi.geometry import matrix_to_rot6d, project, rot6d_to_matrix
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS


@dataclass
class BodyFit:
    """A refit video. Shapes: ``T`` frames, ``nb`` shape parameters."""

    betas: np.ndarray  # (nb,)
    body_pose: np.ndarray  # (T, 21, 3)
    cam_R: np.ndarray  # (T, 3, 3)
    cam_T: np.ndarray  # (T, 3)
    joints: np.ndarray  # (T, 22, 3) body frame
    residual_px: np.ndarray  # (T,) confidence-weighted mean joint error after
    residual_px_init: np.ndarray  # (T,) ... and before


def gmof(r2: torch.Tensor, sigma: float) -> torch.Tensor:
    """Geman-McClure robust penalty of squared residuals: ``sigma^2 r^2 / (sigma^2 + r^2)``."""
    return sigma**2 * r2 / (sigma**2 + r2)


def weighted_joint_error(
    joints_cam: torch.Tensor, K: torch.Tensor, keypoints: torch.Tensor, conf: torch.Tensor
) -> torch.Tensor:
    """Confidence-weighted mean pixel error per frame: ``(T, 22, 3), (4,), (T, 22, 2), (T, 22) -> (T,)``."""
    err = torch.linalg.norm(project(joints_cam, K) - keypoints, dim=-1)
    return (conf * err).sum(-1) / conf.sum(-1).clamp_min(1e-6)


def _check_inputs(keypoints, conf, init_pose, init_cam_R, init_cam_T) -> None:
    T = np.shape(keypoints)[0]
    for name, arr, shape in (
        ("keypoints", keypoints, (T, NUM_JOINTS, 2)),
        ("keypoint_conf", conf, (T, NUM_JOINTS)),
        ("init_pose", init_pose, (T, NUM_BODY_POSE, 3)),
        ("init_cam_R", init_cam_R, (T, 3, 3)),
        ("init_cam_T", init_cam_T, (T, 3)),
    ):
        if np.shape(arr) != shape:
            raise ValueError(f"{name} must have shape {shape}, got {np.shape(arr)}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} holds NaN or infinite values")


def refit_body(
    body: BodyModel,
    keypoints: np.ndarray,
    conf: np.ndarray,
    K: np.ndarray,
    init_betas: np.ndarray,
    init_pose: np.ndarray,
    init_cam_R: np.ndarray,
    init_cam_T: np.ndarray,
    steps: int = 80,
    lr: float = 0.03,
    sigma_px: float = 30.0,
    pose_prior: float = 2.0,
    shape_prior: float = 0.5,
    smooth: float = 5.0,
) -> BodyFit:
    """Refit a video's body to its 2D keypoints.

    Args:
        keypoints: ``(T, 22, 2)`` pixels; conf: ``(T, 22)`` in [0, 1]; K: ``(4,)`` intrinsics of the annotation.
        init_betas: ``(T, nb)`` or ``(nb,)``: per-frame estimates are averaged into one shape.
        init_pose: ``(T, 21, 3)``; init_cam_R: ``(T, 3, 3)``; init_cam_T: ``(T, 3)``.
        steps, lr: Adam iterations and step size; sigma_px: robust scale; the other weights scale the priors.
    Returns:
        :class:`BodyFit`.
    """
    T = keypoints.shape[0]
    _check_inputs(keypoints, conf, init_pose, init_cam_R, init_cam_T)
    dt = body.dtype
    kp = torch.as_tensor(np.asarray(keypoints), dtype=dt)
    w = torch.as_tensor(np.asarray(conf), dtype=dt)
    Kt = torch.as_tensor(np.asarray(K), dtype=dt)
    b0 = torch.as_tensor(np.atleast_2d(init_betas).mean(0), dtype=dt)
    p0 = torch.as_tensor(np.asarray(init_pose), dtype=dt)
    betas = b0.clone().requires_grad_(True)
    pose = p0.clone().requires_grad_(True)
    r6 = matrix_to_rot6d(torch.as_tensor(np.asarray(init_cam_R), dtype=dt)).clone().requires_grad_(True)
    T0 = torch.as_tensor(np.asarray(init_cam_T), dtype=dt)
    # Depth is poorly conditioned: optimise log-depth and the image-plane offset separately.
    xy = (T0[:, :2] / T0[:, 2:]).clone().requires_grad_(True)
    logz = torch.log(T0[:, 2]).clone().requires_grad_(True)
    opt = torch.optim.Adam([betas, pose, r6, xy, logz], lr=lr)

    def camera():
        z = torch.exp(logz)[:, None]
        return rot6d_to_matrix(r6), torch.cat([xy * z, z], 1)

    def joints_cam():
        out = body(betas[None].expand(T, -1), pose, with_vertices=False)
        R, t = camera()
        return out.joints, out.joints @ R.transpose(1, 2) + t[:, None]

    with torch.no_grad():
        init_err = weighted_joint_error(joints_cam()[1], Kt, kp, w)
    for _ in range(steps):
        opt.zero_grad()
        _, jc = joints_cam()
        r2 = ((project(jc, Kt) - kp) ** 2).sum(-1)
        data = (w * gmof(r2, sigma_px)).sum() / w.sum().clamp_min(1e-6) / sigma_px**2
        loss = data + pose_prior * ((pose - p0) ** 2).mean() + shape_prior * ((betas - b0) ** 2).mean()
        if T > 1:
            R, t = camera()
            loss = loss + smooth * (
                ((pose[1:] - pose[:-1]) ** 2).mean()
                + ((R[1:] - R[:-1]) ** 2).mean()
                + ((torch.log(t[1:, 2]) - torch.log(t[:-1, 2])) ** 2).mean()
            )
        loss.backward()
        opt.step()
    with torch.no_grad():
        j, jc = joints_cam()
        R, t = camera()
        err = weighted_joint_error(jc, Kt, kp, w)
    return BodyFit(
        betas=betas.detach().double().numpy(),
        body_pose=pose.detach().double().numpy(),
        cam_R=R.double().numpy(),
        cam_T=t.double().numpy(),
        joints=j.double().numpy(),
        residual_px=err.double().numpy(),
        residual_px_init=init_err.double().numpy(),
    )


@dataclass(frozen=True)
class RefitProblem:
    """One video's inputs to :func:`refit_bodies`, as :func:`refit_body` takes them (``T`` frames)."""

    keypoints: np.ndarray  # (T, 22, 2) pixels
    conf: np.ndarray  # (T, 22)
    K: np.ndarray  # (4,)
    init_betas: np.ndarray  # (T, nb) or (nb,)
    init_pose: np.ndarray  # (T, 21, 3)
    init_cam_R: np.ndarray  # (T, 3, 3)
    init_cam_T: np.ndarray  # (T, 3)

    def arguments(self) -> dict:
        """:func:`refit_body`'s keyword arguments (the arrays themselves, not copies)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def refit_bodies(
    body: BodyModel,
    problems: list[RefitProblem],
    *,
    steps: int,
    lr: float,
    sigma_px: float,
    pose_prior: float,
    shape_prior: float,
    smooth: float,
) -> list[BodyFit]:
    """Refit several videos' bodies in one batch: :func:`refit_body`'s objective and optimiser for each video,
    to float32 rounding (see the module docstring).

    The videos are padded to the longest one's ``Tmax`` frames (a padded frame repeats the video's first one and
    weighs nothing, so its parameters get no gradient and Adam leaves them unchanged); every reduction of
    :func:`refit_body` (the data term's confidence normalisation, the priors' and the smoothness terms' means) is
    taken per video over its own frames, and the loss is their sum.

    Args:
        problems: the videos, ``V`` of them (:class:`RefitProblem`); the weights as :func:`refit_body`'s (given
            every one: the annotate settings' ``body``, no second home for their defaults).
    Returns:
        one :class:`BodyFit` per problem, in order.
    """
    if not problems:
        return []
    for p in problems:
        _check_inputs(p.keypoints, p.conf, p.init_pose, p.init_cam_R, p.init_cam_T)
    dt = body.dtype
    n = [int(np.shape(p.keypoints)[0]) for p in problems]
    V, Tm = len(problems), max(n)
    rows = [np.concatenate([np.arange(t), np.zeros(Tm - t, np.int64)]) for t in n]  # padding repeats frame 0

    def stack(field):
        """``(V, Tm, ...)``: a per-frame field of every video, padded."""
        return torch.as_tensor(np.stack([np.asarray(getattr(p, field))[r] for p, r in zip(problems, rows)]), dtype=dt)

    frame = torch.as_tensor(np.stack([np.arange(Tm) < t for t in n]), dtype=dt)  # (V, Tm) real frames
    kp = stack("keypoints")  # (V, Tm, 22, 2)
    w = stack("conf") * frame[..., None]  # (V, Tm, 22)
    Kt = torch.as_tensor(np.stack([np.asarray(p.K) for p in problems]), dtype=dt)[:, None]  # (V, 1, 4)
    b0 = torch.as_tensor(np.stack([np.atleast_2d(p.init_betas).mean(0) for p in problems]), dtype=dt)  # (V, nb)
    p0 = stack("init_pose")  # (V, Tm, 21, 3)
    T0 = stack("init_cam_T")  # (V, Tm, 3)
    betas = b0.clone().requires_grad_(True)
    pose = p0.clone().requires_grad_(True)
    r6 = matrix_to_rot6d(stack("init_cam_R")).clone().requires_grad_(True)
    xy = (T0[..., :2] / T0[..., 2:]).clone().requires_grad_(True)
    logz = torch.log(T0[..., 2]).clone().requires_grad_(True)
    opt = torch.optim.Adam([betas, pose, r6, xy, logz], lr=lr)
    count = torch.as_tensor(n, dtype=dt)  # (V,) frames per video
    pairs = frame[:, 1:]  # (V, Tm - 1) consecutive pairs of real frames (the padding is at the end; none for T = 1)
    npairs = (count - 1).clamp_min(1)  # (V,) the smoothness means' denominators

    def camera():
        z = torch.exp(logz)[..., None]
        return rot6d_to_matrix(r6), torch.cat([xy * z, z], -1)

    def joints_cam():
        out = body(
            betas[:, None].expand(V, Tm, -1).reshape(V * Tm, -1),
            pose.reshape(V * Tm, NUM_BODY_POSE, 3),
            with_vertices=False,
        )
        j = out.joints.reshape(V, Tm, NUM_JOINTS, 3)
        R, t = camera()
        return j, j @ R.transpose(-1, -2) + t[..., None, :]

    def per_frame_error(jc):
        err = torch.linalg.norm(project(jc, Kt) - kp, dim=-1)  # (V, Tm, 22)
        return (w * err).sum(-1) / w.sum(-1).clamp_min(1e-6)

    with torch.no_grad():
        init_err = per_frame_error(joints_cam()[1])
    for _ in range(steps):
        opt.zero_grad()
        _, jc = joints_cam()
        r2 = ((project(jc, Kt) - kp) ** 2).sum(-1)
        data = (w * gmof(r2, sigma_px)).sum((1, 2)) / w.sum((1, 2)).clamp_min(1e-6) / sigma_px**2
        pose_term = (((pose - p0) ** 2).sum((2, 3)) * frame).sum(1) / (count * pose[0, 0].numel())
        loss_v = data + pose_prior * pose_term + shape_prior * ((betas - b0) ** 2).mean(1)
        R, t = camera()
        smooth_v = (
            (((pose[:, 1:] - pose[:, :-1]) ** 2).sum((2, 3)) * pairs).sum(1) / (npairs * pose[0, 0].numel())
            + (((R[:, 1:] - R[:, :-1]) ** 2).sum((2, 3)) * pairs).sum(1) / (npairs * 9)
            + (((torch.log(t[:, 1:, 2]) - torch.log(t[:, :-1, 2])) ** 2) * pairs).sum(1) / npairs
        )
        loss = (loss_v + smooth * smooth_v).sum()
        loss.backward()
        opt.step()
    with torch.no_grad():
        j, jc = joints_cam()
        R, t = camera()
        err = per_frame_error(jc)
    return [
        BodyFit(
            betas=betas[v].detach().double().numpy(),
            body_pose=pose[v, : n[v]].detach().double().numpy(),
            cam_R=R[v, : n[v]].double().numpy(),
            cam_T=t[v, : n[v]].double().numpy(),
            joints=j[v, : n[v]].double().numpy(),
            residual_px=err[v, : n[v]].double().numpy(),
            residual_px_init=init_err[v, : n[v]].double().numpy(),
        )
        for v in range(V)
    ]
