"""Step 2 of the annotation: refit the body estimate to the 2D keypoints (paper: "We further tune the SMPL
parameters predicted by SMPLer-X using reprojection loss").

Per video, batched over its frames: one shape shared by the video, per-frame pose and camera (the camera pose
is the body's global pose, docs/conventions.md: ``X_cam = cam_R @ X + cam_T``). The loss is the confidence-weighted
Geman-McClure reprojection error of the 22 joints, a pose prior pulling towards the estimate, a shape prior,
and temporal smoothness of pose and camera between consecutive frames.

:func:`refit_body` fits one video; :func:`refit_bodies` fits several in one batch, bit for bit what each gives
alone: every video keeps its own objective, parameters and Adam state; an operation that rounds the same in any
batch runs once on all frames, one that does not (a matrix product, a sum, Anny's ``atan2``) on each video's own
rows. A video of a few frames is overhead-bound, so the batch makes the refit of 40 videos of 3 frames about
4.5x faster here.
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
    _check_inputs(keypoints, conf, init_pose, init_cam_R, init_cam_T)
    dt = body.dtype
    v = _VideoTargets.of(RefitProblem(keypoints, conf, K, init_betas, init_pose, init_cam_R, init_cam_T), dt)
    T = v.kp.shape[0]
    betas = v.b0.clone().requires_grad_(True)
    pose = v.p0.clone().requires_grad_(True)
    r6 = v.r6.clone().requires_grad_(True)
    xy = v.xy.clone().requires_grad_(True)
    logz = v.logz.clone().requires_grad_(True)
    opt = torch.optim.Adam([betas, pose, r6, xy, logz], lr=lr)

    def camera():
        return _camera(r6, xy, logz)

    def joints_cam():
        out = body(betas[None].expand(T, -1), pose, with_vertices=False)
        R, t = camera()
        return out.joints, out.joints @ R.transpose(1, 2) + t[:, None]

    with torch.no_grad():
        init_err = weighted_joint_error(joints_cam()[1], v.Kt, v.kp, v.w)
    for _ in range(steps):
        opt.zero_grad()
        _, jc = joints_cam()
        loss = _video_loss(jc, v, pose, betas, camera, sigma_px, pose_prior, shape_prior, smooth)
        loss.backward()
        opt.step()
    with torch.no_grad():
        j, jc = joints_cam()
        R, t = camera()
        err = weighted_joint_error(jc, v.Kt, v.kp, v.w)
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
class _VideoTargets:
    """One video's fixed tensors and starting parameters (``T`` frames), as :func:`refit_body` builds them."""

    kp: torch.Tensor  # (T, 22, 2)
    w: torch.Tensor  # (T, 22)
    Kt: torch.Tensor  # (4,)
    b0: torch.Tensor  # (nb,)
    p0: torch.Tensor  # (T, 21, 3)
    r6: torch.Tensor  # (T, 6)
    xy: torch.Tensor  # (T, 2)
    logz: torch.Tensor  # (T,)

    @classmethod
    def of(cls, p: RefitProblem, dt: torch.dtype) -> _VideoTargets:
        T0 = torch.as_tensor(np.asarray(p.init_cam_T), dtype=dt)
        return cls(
            kp=torch.as_tensor(np.asarray(p.keypoints), dtype=dt),
            w=torch.as_tensor(np.asarray(p.conf), dtype=dt),
            Kt=torch.as_tensor(np.asarray(p.K), dtype=dt),
            b0=torch.as_tensor(np.atleast_2d(p.init_betas).mean(0), dtype=dt),
            p0=torch.as_tensor(np.asarray(p.init_pose), dtype=dt),
            r6=matrix_to_rot6d(torch.as_tensor(np.asarray(p.init_cam_R), dtype=dt)),
            # Depth is poorly conditioned: optimise log-depth and the image-plane offset separately.
            xy=T0[:, :2] / T0[:, 2:],
            logz=torch.log(T0[:, 2]),
        )


def _camera(r6: torch.Tensor, xy: torch.Tensor, logz: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(T, 3, 3)`` rotations and ``(T, 3)`` translations of the camera parameters."""
    z = torch.exp(logz)[:, None]
    return rot6d_to_matrix(r6), torch.cat([xy * z, z], 1)


def _video_loss(jc, v: _VideoTargets, pose, betas, camera, sigma_px, pose_prior, shape_prior, smooth) -> torch.Tensor:
    """One video's refit objective: ``jc (T, 22, 3)`` its joints in the camera frame, ``pose (T, 21, 3)`` and
    ``betas (nb,)`` its parameters, ``camera()`` its ``(R, t)`` (computed again for the smoothness term)."""
    r2 = ((project(jc, v.Kt) - v.kp) ** 2).sum(-1)
    data = (v.w * gmof(r2, sigma_px)).sum() / v.w.sum().clamp_min(1e-6) / sigma_px**2
    loss = data + pose_prior * ((pose - v.p0) ** 2).mean() + shape_prior * ((betas - v.b0) ** 2).mean()
    if pose.shape[0] > 1:
        R, t = camera()
        loss = loss + smooth * (
            ((pose[1:] - pose[:-1]) ** 2).mean()
            + ((R[1:] - R[:-1]) ** 2).mean()
            + ((torch.log(t[1:, 2]) - torch.log(t[:-1, 2])) ** 2).mean()
        )
    return loss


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
    """Refit several videos' bodies in one batch, bit for bit what :func:`refit_body` gives each video alone.

    The parameters of all videos are stacked, frame after frame, in one tensor per kind, which Adam updates
    elementwise. Every operation that rounds the same in any batch (elementwise arithmetic, ``exp``, ``log``,
    the small per-frame matrix products) runs once on all frames; what rounds by the batch's size runs on each
    video's own rows, as alone: the body's rest skeleton (:meth:`hoi.body.BodyModel.joints_of_videos`, exact in a
    batch for Anny) and every sum and mean of the objective, taken per video over a row of a group of videos of
    equal length (a contiguous row reduces in the order a video's own tensor does). The terms are built in
    :func:`refit_body`'s order, so that each parameter's gradient sums its contributions in the same order. A body
    that cannot batch its videos exactly (``batches_videos_exactly`` False: SMPL through ``smplx``) refits them
    one at a time. ``tests/test_annotate.py`` checks the equality, bit for bit.

    Args:
        problems: the videos, ``V`` of them (:class:`RefitProblem`); the weights as :func:`refit_body`'s (given
            every one: the annotate settings' ``body``, no second home for their defaults).
    Returns:
        one :class:`BodyFit` per problem, in order.
    """
    weights = dict(steps=steps, lr=lr, sigma_px=sigma_px, pose_prior=pose_prior, shape_prior=shape_prior, smooth=smooth)
    if len(problems) < 2 or not body.batches_videos_exactly:
        return [refit_body(body, **p.arguments(), **weights) for p in problems]
    for p in problems:
        _check_inputs(p.keypoints, p.conf, p.init_pose, p.init_cam_R, p.init_cam_T)
    dt = body.dtype
    videos = [_VideoTargets.of(p, dt) for p in problems]
    n = [v.kp.shape[0] for v in videos]
    rows = [slice(a, a + t) for a, t in zip(np.cumsum([0] + n[:-1]).tolist(), n)]
    p0, b0 = torch.cat([v.p0 for v in videos]), torch.stack([v.b0 for v in videos])
    betas = b0.clone().requires_grad_(True)  # (V, nb)
    pose = p0.clone().requires_grad_(True)  # (N, 21, 3), the videos' frames in turn
    r6 = torch.cat([v.r6 for v in videos]).clone().requires_grad_(True)
    xy = torch.cat([v.xy for v in videos]).clone().requires_grad_(True)
    logz = torch.cat([v.logz for v in videos]).clone().requires_grad_(True)
    opt = torch.optim.Adam([betas, pose, r6, xy, logz], lr=lr)

    def camera(r):
        return _camera(r6[r], xy[r], logz[r])

    def joints_cam():
        j = body.joints_of_videos(betas, pose, n)
        for r in rows:
            R, t = camera(r)
            yield j[r], j[r] @ R.transpose(1, 2) + t[:, None]

    with torch.no_grad():
        init_err = [weighted_joint_error(jc, v.Kt, v.kp, v.w) for (_, jc), v in zip(joints_cam(), videos)]
    kp, w = torch.cat([v.kp for v in videos]), torch.cat([v.w for v in videos])  # (N, 22, 2), (N, 22)
    Kr = torch.cat([v.Kt.expand(t, 4) for v, t in zip(videos, n)])  # (N, 4): each frame its video's intrinsics
    groups = _length_groups(n, rows, [v.w.sum().clamp_min(1e-6) for v in videos])
    for _ in range(steps):
        opt.zero_grad()
        # refit_body's terms, every elementwise operation on all frames at once (they round the same in any batch)
        # and every mean over a video's own frames (a row of a group of equal-length videos, as alone)
        R, t = _camera(r6, xy, logz)
        jc = body.joints_of_videos(betas, pose, n) @ R.transpose(1, 2) + t[:, None]
        g = w * gmof(((project(jc, Kr) - kp) ** 2).sum(-1), sigma_px)
        prior = (pose - p0) ** 2
        shape = ((betas - b0) ** 2).mean(1)  # (V,)
        R2, t2 = _camera(r6, xy, logz)  # refit_body's smoothness term computes the camera again
        dp, dR = (pose[1:] - pose[:-1]) ** 2, (R2[1:] - R2[:-1]) ** 2
        dz = (torch.log(t2[1:, 2]) - torch.log(t2[:-1, 2])) ** 2
        loss = 0.0
        for grp in groups:
            data = grp.sums(g) / grp.w_sum / sigma_px**2
            loss_g = data + pose_prior * grp.means(prior) + shape_prior * shape[grp.videos]
            if grp.T > 1:
                loss_g = loss_g + smooth * (grp.pair_means(dp) + grp.pair_means(dR) + grp.pair_means(dz))
            loss = loss + loss_g.sum()
        loss.backward()
        opt.step()
    fits = []
    with torch.no_grad():
        for i, ((j, jc), v, r) in enumerate(zip(joints_cam(), videos, rows)):
            R, t = camera(r)
            fits.append(
                BodyFit(
                    betas=betas[i].detach().double().numpy(),
                    body_pose=pose[r].detach().double().numpy(),
                    cam_R=R.double().numpy(),
                    cam_T=t.double().numpy(),
                    joints=j.double().numpy(),
                    residual_px=weighted_joint_error(jc, v.Kt, v.kp, v.w).double().numpy(),
                    residual_px_init=init_err[i].double().numpy(),
                )
            )
    return fits


def _length_groups(n: list[int], rows: list[slice], w_sum: list[torch.Tensor]) -> list[_LengthGroup]:
    """The videos of a batch grouped by their number of frames ``T`` (:func:`refit_bodies`): per group, the rows of
    its videos' frames (and of their consecutive pairs) in the stacked tensors, so that a mean over each video's
    frames is one row of a ``(G, T * ...)`` view, reduced as one video's tensor is alone."""
    groups = []
    for T in sorted(set(n)):
        vids = [i for i, t in enumerate(n) if t == T]
        frames = torch.cat([torch.arange(rows[i].start, rows[i].stop) for i in vids])
        pairs = torch.cat([torch.arange(rows[i].start, rows[i].stop - 1) for i in vids])
        groups.append(_LengthGroup(T, torch.tensor(vids), frames, pairs, torch.stack([w_sum[i] for i in vids])))
    return groups


@dataclass(frozen=True)
class _LengthGroup:
    T: int
    videos: torch.Tensor  # (G,) video indices
    frames: torch.Tensor  # (G * T,) their frames' rows
    pairs: torch.Tensor  # (G * (T - 1),) their consecutive pairs' rows (a pair's first frame)
    w_sum: torch.Tensor  # (G,) the confidence normalisation of refit_body's data term

    def sums(self, x: torch.Tensor) -> torch.Tensor:
        """``(G,)``: each video's sum of ``x (N, ...)`` over its frames."""
        return x.index_select(0, self.frames).reshape(len(self.videos), -1).sum(1)

    def means(self, x: torch.Tensor) -> torch.Tensor:
        """``(G,)``: each video's mean of ``x (N, ...)`` over its frames."""
        return x.index_select(0, self.frames).reshape(len(self.videos), -1).mean(1)

    def pair_means(self, x: torch.Tensor) -> torch.Tensor:
        """``(G,)``: each video's mean of ``x (N - 1, ...)`` over its consecutive pairs (``T > 1``)."""
        return x.index_select(0, self.pairs).reshape(len(self.videos), -1).mean(1)
