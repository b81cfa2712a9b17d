"""The post-optimisation losses (paper eq. 9-11 and PHOSA's interaction terms), batched over test frames.

Every loss takes tensors with a leading frame dimension ``B`` and returns a ``(B,)`` tensor (one value per frame),
so a fit of many frames sums independent problems. Frames of reference follow docs/conventions.md: 3D points in the body
frame, ``X_cam = cam_R @ X + cam_T``, pixels ``u = fx X / Z + cx``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from hoi.geometry import points_to_25d, project
from hoi.settings.fit import CONTACT_FORMS, PRIOR_REDUCTIONS

__all__ = [
    "coarse_interaction_loss",
    "ContactWeights",
    "contact_loss",
    "correspondence_loss",
    "fine_interaction_loss",
    "joint_loss",
    "norm_loss",
    "ordinal_depth_loss",
    "prior_loss",
    "splat_depth",
]


def joint_loss(joints_cam: torch.Tensor, K: torch.Tensor, keypoints: torch.Tensor, conf: torch.Tensor) -> torch.Tensor:
    """L_J: confidence-weighted squared reprojection error of the body joints (px², mean over joints).

    Args:
        joints_cam: ``(B, J, 3)`` joints in the camera frame; K: ``(B, 4)``.
        keypoints: ``(B, J, 2)`` detected pixels; conf: ``(B, J)`` confidences (0 where missing).
    Returns:
        ``(B,)``.
    """
    uv = project(joints_cam, K)
    r2 = ((uv - torch.nan_to_num(keypoints)) ** 2).sum(-1)
    return (conf * r2).sum(-1) / conf.sum(-1).clamp_min(1e-9)


def correspondence_loss(
    obj_points_cam: torch.Tensor, K: torch.Tensor, pixels: torch.Tensor, weights: torch.Tensor, trim: float = 0.02
) -> torch.Tensor:
    """L_coor: squared reprojection error (px²) of correspondence-map pixels, the worst ``trim`` share dropped.

    Args:
        obj_points_cam: ``(B, G, M, 3)`` the template coordinates of ``M`` mask pixels under ``G`` symmetric
            alternatives, posed into the camera frame; K: ``(B, 4)``.
        pixels: ``(B, M, 2)`` the pixel centres; weights: ``(B, M)`` 1 for real pixels, 0 for padding.
    Returns:
        ``(B,)``: the minimum over the ``G`` alternatives of the trimmed mean.
    """
    B, G, M, _ = obj_points_cam.shape
    uv = project(obj_points_cam, K[:, None].expand(B, G, 4))
    r2 = ((uv - pixels[:, None]) ** 2).sum(-1)  # (B, G, M)
    w = weights[:, None].expand(B, G, M)
    if trim > 0:
        with torch.no_grad():
            n = w.sum(-1, keepdim=True)
            masked = torch.where(w > 0, r2, torch.full_like(r2, -1.0))
            rank = masked.argsort(-1, descending=True).argsort(-1).to(r2.dtype)  # 0 = worst real pixel
            keep = (rank >= torch.floor(trim * n)) & (w > 0)
        w = w * keep
    per_alt = (w * r2).sum(-1) / w.sum(-1).clamp_min(1e-9)
    return per_alt.min(-1).values


def norm_loss(
    body_pose: torch.Tensor,
    init_body_pose: torch.Tensor,
    betas: torch.Tensor,
    init_betas: torch.Tensor,
    pose_weight: float = 1.0,
    shape_weight: float = 1.0,
) -> torch.Tensor:
    """L_norm: the body's pose and shape kept near the estimate (sums of squares, radians and shape units).

    The object's scale term ``(s - 1)^2`` is separate (``lambda_scale``, the authors' ``ObjectScaleLoss``).

    Args:
        body_pose, init_body_pose: ``(B, 21, 3)``; betas, init_betas: ``(B, nb)``.
    Returns:
        ``(B,)``.
    """
    pose = ((body_pose - init_body_pose) ** 2).flatten(1).sum(-1)
    shape = ((betas - init_betas) ** 2).sum(-1)
    return pose_weight * pose + shape_weight * shape


def prior_loss(
    flow, features: torch.Tensor | None, keypoints_3d: torch.Tensor, cameras: torch.Tensor, reduction: str = "per_dim"
) -> torch.Tensor:
    """L_prior: mean over the ``m`` virtual cameras of ``-log p(X_2.5D | I)`` (nats).

    The paper writes ``-sum_i log p(X_2.5D^(i) | I)`` over the views; the authors' code takes the mean over the
    views (and the frames) of ``-log p / D``. ``reduction``: ``per_dim`` divides by the item's dimension ``D``
    (the authors' code), ``full`` does not (the whole item's NLL); both average over the views, so ``m`` does not
    change the loss's scale.

    Args:
        flow: a :class:`hoi.flow.HOIFlow` in eval mode; features: ``(B, C)`` the test images' condition features
            (``flow.encode``), or None for an unconditional flow.
        keypoints_3d: ``(B, n, 3)`` the 22 joints and the object keypoints in the body frame.
        cameras: ``(B, m, 3)`` the virtual camera centres in the body frame.
    Returns:
        ``(B,)``.
    """
    if reduction not in PRIOR_REDUCTIONS:
        raise ValueError(f"prior_loss: reduction must be one of {PRIOR_REDUCTIONS}, got {reduction!r}")
    B, m, _ = cameras.shape
    items = points_to_25d(keypoints_3d[:, None].expand(B, m, *keypoints_3d.shape[1:]), cameras)  # (B, m, n+1, 3)
    x = items.reshape(B, m, -1)
    if features is None:
        lp = flow.log_prob(x.reshape(B * m, -1)).reshape(B, m)
    else:
        lp = flow.log_prob(x, features=features)
    nll = -lp.mean(-1)
    return nll / x.shape[-1] if reduction == "per_dim" else nll


@dataclass(frozen=True)
class ContactWeights:
    """What :func:`contact_loss` derives from the candidates' weights alone, once for every step that reuses them.

    Attributes:
        valid: ``(B, N, M)`` bool, both candidates real; pair: ``(B, N, M)`` ``a_i b_j`` (``paper``) or None.
        body, obj: ``(B, N)``, ``(B, M)`` the weights of the two means (0 in a frame without candidates on a side).
        body_total, obj_total: ``(B,)`` their sums, at least 1e-9.
    """

    valid: torch.Tensor
    pair: torch.Tensor | None
    body: torch.Tensor
    obj: torch.Tensor
    body_total: torch.Tensor
    obj_total: torch.Tensor

    @classmethod
    def of(cls, body_weights: torch.Tensor, obj_weights: torch.Tensor, form: str = "paper") -> ContactWeights:
        """The derived weights of ``body_weights (B, N)`` and ``obj_weights (B, M)`` for ``form``."""
        if form not in CONTACT_FORMS:
            raise ValueError(f"contact_loss: form must be one of {CONTACT_FORMS}, got {form!r}")
        bv, ov = body_weights > 0, obj_weights > 0
        has = bv.any(-1) & ov.any(-1)
        valid = bv[:, :, None] & ov[:, None, :]
        pair = body_weights[:, :, None] * obj_weights[:, None, :] if form == "paper" else None
        if form == "paper":
            wb, wo = bv.to(body_weights.dtype), ov.to(obj_weights.dtype)
        else:
            wb, wo = body_weights, obj_weights
        wb, wo = wb * has[:, None], wo * has[:, None]
        return cls(valid, pair, wb, wo, wb.sum(-1).clamp_min(1e-9), wo.sum(-1).clamp_min(1e-9))


def contact_loss(
    body_points: torch.Tensor,
    body_weights: torch.Tensor | None,
    obj_points: torch.Tensor,
    obj_weights: torch.Tensor | None,
    form: str = "paper",
    weights: ContactWeights | None = None,
) -> torch.Tensor:
    """L_contact between the body's and the object's contact candidates (metres).

    ``paper``: ``(1/|C_h|) sum_i min_j w_ij d_ij + (1/|C_o|) sum_j min_i w_ij d_ij`` with ``w_ij = a_i b_j``
    (``a_i = c_i c̄_i`` of the body, ``b_j`` of the object) and ``d_ij`` the Euclidean distance: the paper's
    equation and the authors' ``ContactLoss`` (weights applied before the min, plain means over the candidates).
    ``normalised``: ``sum_i a_i min_j d_ij / sum_i a_i + sum_j b_j min_i d_ij / sum_j b_j`` (this project's earlier
    form, kept as a named option).

    Args:
        body_points: ``(B, N, 3)``; body_weights: ``(B, N)`` the candidates' weights ``a_i`` (0 = padding).
        obj_points: ``(B, M, 3)``; obj_weights: ``(B, M)`` the weights ``b_j``.
        weights: ``ContactWeights.of(body_weights, obj_weights, form)``, computed once where the fit's steps reuse
            the same candidates (the weights and ``form`` are then not read); the same values as without.
    Returns:
        ``(B,)``; 0 for a frame without candidates on either side.
    """
    w = weights if weights is not None else ContactWeights.of(body_weights, obj_weights, form)
    d = torch.cdist(body_points, obj_points)  # (B, N, M)
    if w.pair is not None:
        d = d * w.pair
    masked = torch.where(w.valid, d, float("inf"))  # one (B, N, M) tensor for both minima
    d_bo = torch.nan_to_num(masked.min(2).values, posinf=0.0)  # (B, N)
    d_ob = torch.nan_to_num(masked.min(1).values, posinf=0.0)  # (B, M)
    return ((w.body * d_bo).sum(-1) / w.body_total) + ((w.obj * d_ob).sum(-1) / w.obj_total)


def coarse_interaction_loss(body_vertices: torch.Tensor, obj_vertices: torch.Tensor) -> torch.Tensor:
    """PHOSA's coarse interaction: the distance (metres) between the body's and the object's centroids, applied
    where their 3D bounding boxes overlap.

    Args:
        body_vertices: ``(B, Vb, 3)``; obj_vertices: ``(B, Vo, 3)`` in one frame (the body frame).
    Returns:
        ``(B,)``.
    """
    with torch.no_grad():
        lo = torch.maximum(body_vertices.amin(1), obj_vertices.amin(1))
        hi = torch.minimum(body_vertices.amax(1), obj_vertices.amax(1))
        overlap = (hi >= lo).all(-1)
    d = (body_vertices.mean(1) - obj_vertices.mean(1)).norm(dim=-1)
    return d * overlap


def fine_interaction_loss(
    body_vertices: torch.Tensor, obj_vertices: torch.Tensor, pairs, threshold: float
) -> torch.Tensor:
    """PHOSA's fine interaction: for each (body part, object part) pair whose centroids are closer than
    ``threshold`` metres, the distance between the centroids (summed over pairs).

    Args:
        body_vertices: ``(B, Vb, 3)``; obj_vertices: ``(B, Vo, 3)``.
        pairs: a sequence of ``(body index tensor, object index tensor)``.
    Returns:
        ``(B,)``.
    """
    total = body_vertices.new_zeros(body_vertices.shape[0])
    for bi, oi in pairs:
        d = (body_vertices[:, bi].mean(1) - obj_vertices[:, oi].mean(1)).norm(dim=-1)
        total = total + d * (d.detach() < threshold)
    return total


def splat_depth(points_cam: torch.Tensor, K: torch.Tensor, width: int, height: int, stride: int = 4) -> torch.Tensor:
    """Depth map by point splatting: each cell of a ``stride``-subsampled pixel grid takes the smallest camera
    depth of the points projecting into it (differentiable in the depth of that point).

    Args:
        points_cam: ``(B, N, 3)``; K: ``(B, 4)``.
    Returns:
        ``(B, ceil(H / stride), ceil(W / stride))``, ``+inf`` where no point falls.
    """
    B, N, _ = points_cam.shape
    h, w = -(-height // stride), -(-width // stride)
    uv = project(points_cam, K).detach()
    col = torch.floor(uv[..., 0] / stride).long()
    row = torch.floor(uv[..., 1] / stride).long()
    z = points_cam[..., 2]
    ok = (col >= 0) & (col < w) & (row >= 0) & (row < h) & (z.detach() > 1e-3)
    flat = torch.where(ok, row * w + col, torch.full_like(col, h * w))  # off-image points go to a spare cell
    out = z.new_full((B, h * w + 1), float("inf"))
    out = out.scatter_reduce(1, flat, z, reduce="amin", include_self=True)
    return out[:, : h * w].reshape(B, h, w)


def ordinal_depth_loss(
    body_depth: torch.Tensor, obj_depth: torch.Tensor, person_mask: torch.Tensor, object_mask: torch.Tensor
) -> torch.Tensor:
    """PHOSA's ordinal depth loss: where both meshes cover a cell, the segmentation says which is in front;
    ``log(1 + exp(D_front - D_back))`` penalises the wrong order (mean over such cells).

    Args:
        body_depth, obj_depth: ``(B, h, w)`` splatted depths (``+inf`` = not covered).
        person_mask, object_mask: ``(B, h, w)`` bool, the detected masks on the same grid.
    Returns:
        ``(B,)``.
    """
    both = torch.isfinite(body_depth) & torch.isfinite(obj_depth)
    db = torch.where(both, body_depth, torch.zeros_like(body_depth))
    do = torch.where(both, obj_depth, torch.zeros_like(obj_depth))
    person_front = both & person_mask & ~object_mask
    object_front = both & object_mask & ~person_mask
    loss = torch.nn.functional.softplus(db - do) * person_front + torch.nn.functional.softplus(do - db) * object_front
    n = (person_front | object_front).sum((1, 2)).clamp_min(1)
    return loss.sum((1, 2)) / n
