"""Post-optimisation of test frames: body, object pose and scale, with the 2D prior and the contact loss (paper
"Human-Object Reconstruction with 2D Prior"), or PHOSA's interaction losses in their place.

Parameterisation (per frame; all optimised jointly, frames independent):

- body: ``betas (nb,)``, ``body_pose (21, 3)``, the camera rotation ``cam_R`` (6D) and ``cam_T = z_b (x_b, y_b, 1)``
  with ``log z_b`` optimised (depth moves along the pelvis's viewing ray);
- object, in the camera frame: rotation ``R_c`` (6D), ``t_c = z_o (x_o, y_o, 1)`` with ``z_o = s / sigma``;
  ``log s`` and ``log sigma`` are optimised. The image fixes ``sigma`` (apparent size) and ``(x_o, y_o)``; ``s``
  moves the object along the scale-depth ambiguity, the one coordinate the image leaves open, which the prior
  and the contact loss decide against ``(s - 1)^2``;
- virtual camera centres ``(m, 3)`` in the body frame, drawn from the flow and then optimised (paper eq. 10).

Relative pose (docs/conventions.md): ``R_rel = cam_R^T R_c``, ``t_rel = cam_R^T (t_c - cam_T)``.

Phases (the authors' schedule, ``optimize_with_kps_flow_contact_imagewise.py``, with one step in front):

1. ``steps_object``: the object alone against its image evidence (L_coor and the scale term), the body fixed. The
   frame's occlusion map is then computed from the two meshes and the detected masks, giving the contact
   candidates, and the virtual cameras are drawn from the flow. (The authors read precomputed occlusion maps, so
   they need no such step.)
2. ``steps_relative``: the object's pose and scale and the virtual cameras with every object term (L_coor, scale,
   L_prior, L_contact or PHOSA's), the body fixed: the authors' first phase, which tunes the relative pose.
3. ``steps_all``: everything, the body's shape, pose and global pose (its camera rotation and translation)
   included: the authors' second phase, except that they keep the global pose at the estimate (``body_global:
   fixed``); on held-out train videos the free global pose gave better fits for every method (docs/measurements.md).

The authors run 4000 + 1000 steps at lr 0.05 on a GPU; the defaults here are far fewer (a CPU budget). Their weights
are divided by 11 in the second phase, a uniform scale that Adam's steps are blind to, so it is not copied.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from hoi.fit import losses as L
from hoi.geometry import matrix_to_rot6d, rot6d_to_matrix
from hoi.occlusion.contact import contact_candidates
from hoi.occlusion.video import occlusion_for_frames
from hoi.progress import Progress
from hoi.settings.fit import FitSettings
from hoi.tables import pack_mask
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

log = logging.getLogger(__name__)


@dataclass
class FitInputs:
    """What a test frame offers the fit (``B`` frames of one category, one image size).

    Attributes:
        video, frame_id: ``B`` ids.
        K: ``(B, 4)`` intrinsics of the fitting camera; width, height: image size.
        keypoints, keypoint_conf: ``(B, 22, 2)``, ``(B, 22)`` detected body keypoints.
        person_mask, object_mask: ``(B, H, W)`` bool detected masks.
        corr_pixels, corr_coords, corr_weights: ``(B, M, 2)`` pixel centres of the object's correspondence map,
            ``(B, M, 3)`` their template coordinates, ``(B, M)`` 1 for real entries, 0 for padding.
        init_betas, init_body_pose, init_cam_R, init_cam_T: the body estimate ``(B, nb)``, ``(B, 21, 3)``,
            ``(B, 3, 3)``, ``(B, 3)`` (moved to ``K``).
        init_obj_R, init_obj_t: the object estimate in the camera frame ``(B, 3, 3)``, ``(B, 3)``.
        crops: ``(B, S, S, 3)`` uint8 person-object crops (the flow's image condition) or None.
        target_layout: ``(B, n, 3)`` the true joints and object keypoints in the body frame (the ``oracle``
            interaction only; synthetic data), or None.
        archetype: ``(B,)`` int64 the frames' true archetype labels (a flow conditioned on ``archetype``, the
            prior diagnosis's oracle; synthetic data), or None.
        skipped: the test frames left out because they cannot be fitted, ``{"video", "frame_id", "reason",
            "detail"}`` each (:func:`hoi.fit.stage.load_fit_inputs`).
        frame_selection: which test frames these are: ``"interaction frames"`` (those the annotation's interaction
            filter kept, the paper's test images) or every detected frame when none passed the filter.
    """

    video: list
    frame_id: np.ndarray
    K: np.ndarray
    width: int
    height: int
    keypoints: np.ndarray
    keypoint_conf: np.ndarray
    person_mask: np.ndarray
    object_mask: np.ndarray
    corr_pixels: np.ndarray
    corr_coords: np.ndarray
    corr_weights: np.ndarray
    init_betas: np.ndarray
    init_body_pose: np.ndarray
    init_cam_R: np.ndarray
    init_cam_T: np.ndarray
    init_obj_R: np.ndarray
    init_obj_t: np.ndarray
    crops: np.ndarray | None = None
    target_layout: np.ndarray | None = None
    archetype: np.ndarray | None = None
    skipped: list = field(default_factory=list)
    frame_selection: str = "interaction frames"

    def __len__(self) -> int:
        return len(self.frame_id)

    def __post_init__(self):
        B = len(self.frame_id)
        shapes = {
            "K": (B, 4),
            "keypoints": (B, NUM_JOINTS, 2),
            "keypoint_conf": (B, NUM_JOINTS),
            "init_body_pose": (B, NUM_BODY_POSE, 3),
            "init_cam_R": (B, 3, 3),
            "init_cam_T": (B, 3),
            "init_obj_R": (B, 3, 3),
            "init_obj_t": (B, 3),
            "person_mask": (B, self.height, self.width),
            "object_mask": (B, self.height, self.width),
        }
        for name, shape in shapes.items():
            a = np.asarray(getattr(self, name))
            if a.shape != shape:
                raise ValueError(f"FitInputs.{name} must have shape {shape}, got {a.shape}")
        for name in (
            "K",
            "keypoint_conf",
            "init_betas",
            "init_body_pose",
            "init_cam_R",
            "init_cam_T",
            "init_obj_R",
            "init_obj_t",
            "corr_pixels",
            "corr_coords",
            "corr_weights",
        ):
            if not np.isfinite(np.asarray(getattr(self, name), dtype=np.float64)).all():
                raise ValueError(f"FitInputs.{name} holds NaN or infinite values")
        if (np.asarray(self.init_cam_T)[:, 2] <= 0).any() or (np.asarray(self.init_obj_t)[:, 2] <= 0).any():
            raise ValueError("FitInputs: the body and object estimates must lie in front of the camera (z > 0)")


@dataclass
class FitResult:
    """Fitted and initial parameters (body frame, docs/conventions.md) of ``B`` frames, the final per-frame losses, the
    virtual cameras ``(B, m, 3)`` (None without the prior) and the loss history."""

    betas: np.ndarray
    body_pose: np.ndarray
    cam_R: np.ndarray
    cam_T: np.ndarray
    obj_R: np.ndarray
    obj_t: np.ndarray
    obj_scale: np.ndarray
    init: dict
    losses: dict
    contact_candidates: np.ndarray
    virtual_cameras: np.ndarray | None
    history: list = field(default_factory=list)
    seconds: float = 0.0


def relative_object_pose(cam_R, cam_T, R_c, t_c):
    """Object pose in the body frame from its camera-frame pose: ``(R_rel (B, 3, 3), t_rel (B, 3))``."""
    R_rel = cam_R.transpose(-1, -2) @ R_c
    t_rel = ((t_c - cam_T)[..., None, :] @ cam_R)[..., 0, :]
    return R_rel, t_rel


class _Params(torch.nn.Module):
    """The optimised parameters of ``B`` frames (see the module docstring)."""

    def __init__(self, inp: FitInputs, dtype: torch.dtype):
        super().__init__()
        t = lambda a: torch.as_tensor(np.array(a), dtype=dtype)  # noqa: E731
        P = torch.nn.Parameter
        self.betas = P(t(inp.init_betas).clone())
        self.body_pose = P(t(inp.init_body_pose).clone())
        self.cam6d = P(matrix_to_rot6d(t(inp.init_cam_R)).clone())
        T = t(inp.init_cam_T)
        self.body_xy = P(T[:, :2] / T[:, 2:])
        self.log_zb = P(torch.log(T[:, 2]))
        self.obj6d = P(matrix_to_rot6d(t(inp.init_obj_R)).clone())
        to = t(inp.init_obj_t)
        self.obj_xy = P(to[:, :2] / to[:, 2:])
        self.log_s = P(torch.zeros(len(inp), dtype=dtype))  # s = 1 at the start (the category's typical size)
        self.log_sigma = P(-torch.log(to[:, 2]))  # sigma = s / z_o, the apparent size
        self.cameras = P(torch.zeros(len(inp), 1, 3, dtype=dtype))

    def object_parameters(self):
        return [self.obj6d, self.obj_xy, self.log_s, self.log_sigma]

    def state(self) -> dict[str, torch.Tensor]:
        one = torch.ones_like(self.log_zb)[:, None]
        cam_R = rot6d_to_matrix(self.cam6d)
        cam_T = torch.exp(self.log_zb)[:, None] * torch.cat([self.body_xy, one], -1)
        R_c = rot6d_to_matrix(self.obj6d)
        t_c = torch.exp(self.log_s - self.log_sigma)[:, None] * torch.cat([self.obj_xy, one], -1)
        s = torch.exp(self.log_s)
        R_rel, t_rel = relative_object_pose(cam_R, cam_T, R_c, t_c)
        return {"cam_R": cam_R, "cam_T": cam_T, "R_c": R_c, "t_c": t_c, "s": s, "R_rel": R_rel, "t_rel": t_rel}


def posed_object(points: torch.Tensor, st: dict) -> torch.Tensor:
    """Template points ``(P, 3)`` placed in the body frame by a state's ``s, R_rel, t_rel``: ``(B, P, 3)``."""
    return st["s"][:, None, None] * points @ st["R_rel"].transpose(1, 2) + st["t_rel"][:, None]


def _pad(rows: list[np.ndarray], weights: list[np.ndarray], dtype) -> tuple[torch.Tensor, torch.Tensor]:
    n = max(1, max((len(r) for r in rows), default=1))
    idx = np.zeros((len(rows), n), np.int64)
    w = np.zeros((len(rows), n))
    for i, (r, wi) in enumerate(zip(rows, weights)):
        idx[i, : len(r)], w[i, : len(r)] = r, wi
    return torch.as_tensor(idx), torch.as_tensor(w, dtype=dtype)


def _pool_mask(mask: np.ndarray, stride: int) -> torch.Tensor:
    m = torch.as_tensor(np.asarray(mask, dtype=np.float32))[:, None]
    return torch.nn.functional.max_pool2d(m, stride, stride, ceil_mode=True)[:, 0] > 0


class Objective:
    """The fitting objective of one method for ``B`` frames; :meth:`__call__` returns per-term ``(B,)`` losses."""

    def __init__(
        self, inp: FitInputs, body, template, settings: FitSettings, flow=None, features=None, phosa_pairs=None
    ):
        self.inp, self.body, self.template, self.cfg = inp, body, template, settings
        dt = body.dtype
        t = lambda a: torch.as_tensor(np.array(a), dtype=dt)  # noqa: E731
        self.K = t(inp.K)
        self.kp, self.conf = t(np.nan_to_num(inp.keypoints)), t(inp.keypoint_conf)
        self.corr_px, self.corr_w = t(inp.corr_pixels), t(inp.corr_weights)
        S = t(template.symmetry.rotations)  # (G, 3, 3); continuous symmetries need no alternatives
        self.corr_alts = torch.einsum("gij,bmj->bgmi", S, t(inp.corr_coords))  # S_g c
        self.kp_obj = t(template.keypoints)
        self.obj_verts = t(template.vertices)
        self.init_betas, self.init_pose = t(inp.init_betas), t(inp.init_body_pose)
        self.flow, self.features = flow, features
        self.phosa_pairs = phosa_pairs or []
        if settings.interaction == "phosa" and settings.lambda_depth > 0:
            self.pm = _pool_mask(inp.person_mask, settings.depth_stride)
            self.om = _pool_mask(inp.object_mask, settings.depth_stride)
        self.contact = None  # (body idx, body w, object idx, object w) once set
        self._contact_weights = None  # what the loss derives from the weights (L.ContactWeights), once set
        self._fixed_body = None
        self._fixed_body_depth = None
        if settings.interaction == "oracle" and settings.lambda_layout > 0:
            if inp.target_layout is None:
                raise ValueError("fit: the oracle interaction needs the true layouts (FitInputs.target_layout)")
            self.target_layout = t(inp.target_layout)

    def set_contact(self, body_idx, body_w, obj_idx, obj_w):
        self.contact = (body_idx, body_w, obj_idx, obj_w)
        self._contact_weights = L.ContactWeights.of(body_w, obj_w, self.cfg.contact_form)

    def object_terms(self, st) -> dict[str, torch.Tensor]:
        c = self.cfg
        pts = (
            st["s"][:, None, None, None] * self.corr_alts @ st["R_c"][:, None].transpose(-1, -2)
            + st["t_c"][:, None, None]
        )
        return {"coor": c.lambda_coor * L.correspondence_loss(pts, self.K, self.corr_px, self.corr_w, c.trim)}

    def _body(self, params: _Params, phase: int):
        """The body model's output; in phase 2 the body is fixed, so it is computed once and reused."""
        if phase == 2:
            if self._fixed_body is None:
                with torch.no_grad():
                    self._fixed_body = self.body(params.betas, params.body_pose, with_vertices=self.cfg.needs_vertices)
            return self._fixed_body
        self._fixed_body = self._fixed_body_depth = None
        return self.body(params.betas, params.body_pose, with_vertices=self.cfg.needs_vertices)

    def _body_depth(self, vertices: torch.Tensor, st: dict, phase: int) -> torch.Tensor:
        """The body's splatted depth (PHOSA's ordinal depth term). In phase 2 the body and its camera are fixed (not
        optimised), so it is computed once and reused without a graph: the same values, and the same gradients of
        the parameters that phase optimises (none reaches the body's)."""
        if phase == 2 and self._fixed_body_depth is not None:
            return self._fixed_body_depth
        cam = vertices @ st["cam_R"].transpose(1, 2) + st["cam_T"][:, None]
        depth = L.splat_depth(cam, self.K, self.inp.width, self.inp.height, self.cfg.depth_stride)
        if phase == 2:
            self._fixed_body_depth = depth = depth.detach()
        return depth

    def __call__(self, params: _Params, phase: int) -> dict[str, torch.Tensor]:
        c = self.cfg
        st = params.state()
        terms = self.object_terms(st)
        terms["scale"] = c.lambda_scale * (st["s"] - 1.0) ** 2  # the authors' ObjectScaleLoss
        if phase == 1:  # the object alone against its image evidence
            return terms
        need_v = c.needs_vertices
        out = self._body(params, phase)
        if phase == 3:
            joints_cam = out.joints @ st["cam_R"].transpose(1, 2) + st["cam_T"][:, None]
            terms["J"] = c.lambda_j * L.joint_loss(joints_cam, self.K, self.kp, self.conf)
            terms["norm"] = c.lambda_norm * L.norm_loss(
                params.body_pose, self.init_pose, params.betas, self.init_betas, c.pose_weight, c.shape_weight
            )
        X = torch.cat([out.joints, posed_object(self.kp_obj, st)], 1)  # the keypoint layout, body frame
        if c.interaction == "oracle" and c.lambda_layout > 0:
            # the mean squared distance (m^2) of the fitted keypoints to the true layout
            terms["layout"] = c.lambda_layout * ((X - self.target_layout) ** 2).sum(-1).mean(-1)
        if c.uses_prior:
            terms["prior"] = c.lambda_prior * L.prior_loss(
                self.flow, self.features, X, params.cameras, c.prior_reduction
            )
        if need_v:
            vb = out.vertices
            vo = posed_object(self.obj_verts, st)
            if c.uses_contact and self.contact is not None:
                bi, bw, oi, ow = self.contact
                pb = torch.gather(vb, 1, bi[..., None].expand(-1, -1, 3))
                po = torch.gather(vo, 1, oi[..., None].expand(-1, -1, 3))
                terms["contact"] = c.lambda_contact * L.contact_loss(pb, bw, po, ow, weights=self._contact_weights)
            if c.interaction == "phosa":
                if c.lambda_coarse > 0:
                    terms["coarse"] = c.lambda_coarse * L.coarse_interaction_loss(vb, vo)
                if c.lambda_fine > 0 and self.phosa_pairs:
                    terms["fine"] = c.lambda_fine * L.fine_interaction_loss(vb, vo, self.phosa_pairs, c.fine_threshold)
                if c.lambda_depth > 0:
                    db = self._body_depth(vb, st, phase)
                    cam = vo @ st["cam_R"].transpose(1, 2) + st["cam_T"][:, None]
                    do = L.splat_depth(cam, self.K, self.inp.width, self.inp.height, c.depth_stride)
                    terms["depth"] = c.lambda_depth * L.ordinal_depth_loss(db, do, self.pm, self.om)
        return terms


def _run(
    params: _Params,
    objective: Objective,
    phase: int,
    steps: int,
    lr: float,
    history: list,
    progress: Callable | None,
    step0: int,
    bar: Progress | None = None,
) -> None:
    if steps == 0:
        return
    if phase == 1:
        group = params.object_parameters()
    elif phase == 2:
        group = params.object_parameters() + [params.cameras]
    elif objective.cfg.body_global == "fixed":
        glob = {id(params.cam6d), id(params.body_xy), id(params.log_zb)}
        group = [p for p in params.parameters() if id(p) not in glob]
    else:
        group = list(params.parameters())
    # the virtual cameras at their own lr (the authors: 1e-3 for 5000 steps against 0.05; here the same travel in 200)
    cams = [p for p in group if p is params.cameras]
    rest = [p for p in group if p is not params.cameras]
    groups = [{"params": rest}] + ([{"params": cams, "lr": lr * objective.cfg.camera_lr_scale}] if cams else [])
    opt = torch.optim.Adam(groups, lr=lr)
    # Adam's steps have the size of lr even where the objective is flat (the scale-depth valley at the optimum):
    # a cosine decay to 0 lets each phase settle instead of wandering.
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k: 0.5 * (1 + math.cos(math.pi * k / steps)))
    for k in range(steps):
        opt.zero_grad(set_to_none=True)
        terms = objective(params, phase)
        total = sum(v.sum() for v in terms.values())
        total.backward()
        for p in group:  # a frame with a degenerate term must not poison the others
            if p.grad is not None:
                torch.nan_to_num_(p.grad, nan=0.0, posinf=0.0, neginf=0.0)
        opt.step()
        sched.step()
        step = step0 + k + 1
        if k == steps - 1 or step % max(1, objective.cfg.log_every) == 0:
            rec = {
                "step": step,
                "phase": phase,
                "loss": float(total.detach()) / len(params.log_zb),
                **{f"loss_{n}": float(v.detach().mean()) for n, v in terms.items()},
            }
            history.append(rec)
            if progress is not None:
                progress(rec)
            if bar is not None:
                bar.postfix.update(phase=phase, loss=rec["loss"])
        if bar is not None:
            bar.update(1)


def top_candidates(idx: np.ndarray, w: np.ndarray, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_max`` candidates of largest weight (ties: lower index first), indices ascending."""
    if len(idx) <= n_max:
        return idx, w
    keep = np.sort(np.argsort(-w, kind="stable")[:n_max])
    return idx[keep], w[keep]


def contact_candidates_for(
    inp: FitInputs,
    body_vertices: np.ndarray,
    obj_vertices: np.ndarray,
    cam_R,
    cam_T,
    body_faces,
    obj_faces,
    mean_map,
    eta: float,
    max_candidates: int | None = None,
) -> tuple[list, list, list, list, np.ndarray]:
    """Per-frame contact candidates ``C_h``, ``C_o`` (paper): the frame's occlusion map, computed from the current
    meshes and the detected masks, times the category's mean map, above ``eta``; with ``max_candidates``, only
    that many of each side, those of largest weight (a CPU budget: the loss costs ``|C_h| x |C_o|`` distances per
    frame and step; the authors use all on a GPU).

    Args:
        body_vertices: ``(B, Vb, 3)``, obj_vertices: ``(B, Vo, 3)`` body frame; cam_R ``(B, 3, 3)``, cam_T ``(B, 3)``.
        mean_map: a :class:`hoi.occlusion.MeanOcclusion`.
    Returns:
        body indices, body weights, object indices, object weights (lists of per-frame arrays) and ``(B, 2)``
        candidate counts.
    """

    occ = occlusion_for_frames(
        body_vertices,
        body_faces,
        obj_vertices,
        obj_faces,
        inp.K,
        inp.width,
        inp.height,
        [pack_mask(m) for m in inp.person_mask],
        [pack_mask(m) for m in inp.object_mask],
        cam_R=cam_R,
        cam_T=cam_T,
    )
    cb, co = occ.unpacked()
    out = ([], [], [], [])
    counts = np.zeros((len(inp), 2), np.int64)
    for i in range(len(inp)):
        bi, bw = contact_candidates(cb[i], mean_map.body, eta)
        oi, ow = contact_candidates(co[i], mean_map.object, eta)
        if max_candidates is not None:
            (bi, bw), (oi, ow) = top_candidates(bi, bw, max_candidates), top_candidates(oi, ow, max_candidates)
        for lst, v in zip(out, (bi, bw, oi, ow)):
            lst.append(v)
        counts[i] = len(bi), len(oi)
    return (*out, counts)


def initial_estimate(inp: FitInputs, dtype: torch.dtype = torch.float64) -> dict[str, np.ndarray]:
    """The fit's starting point, the detectors' estimates in the body frame (what every method starts from):
    ``betas (B, nb)``, ``body_pose (B, 21, 3)``, ``cam_R (B, 3, 3)``, ``cam_T (B, 3)``, ``obj_R (B, 3, 3)``,
    ``obj_t (B, 3)`` (relative to the body), ``obj_scale (B,)`` (1)."""
    with torch.no_grad():
        st = _Params(inp, dtype).state()
    npy = lambda x: x.detach().double().numpy()  # noqa: E731
    return {
        "betas": np.asarray(inp.init_betas, np.float64),
        "body_pose": np.asarray(inp.init_body_pose, np.float64),
        "cam_R": npy(st["cam_R"]),
        "cam_T": npy(st["cam_T"]),
        "obj_R": npy(st["R_rel"]),
        "obj_t": npy(st["t_rel"]),
        "obj_scale": npy(st["s"]),
    }


def draw_virtual_cameras(flow, features: torch.Tensor | None, B: int, m: int, seed: int) -> torch.Tensor:
    """``m`` virtual camera centres per frame drawn from the flow (the ``t_cam`` rows of its samples), seeded:
    ``(B, m, 3)``, each frame's own memory. ``features``: ``(B, C)`` condition features, or None (one draw shared
    by every frame)."""
    gen = torch.Generator().manual_seed(int(seed))
    with torch.no_grad():
        x = (
            flow.sample(m, features=features, generator=gen)
            if features is not None
            else flow.sample(m, generator=gen).expand(B, -1, -1)
        )
    return x.reshape(B, m, -1)[..., -3:].clone()


def condition_features(flow, inp: FitInputs, dtype=torch.float64) -> torch.Tensor | None:
    """The flow's condition features ``(B, cond_dim)`` of the frames (None for an unconditioned flow): the encoded
    crops (``image``) or the true archetype labels (``archetype``). ValueError when the inputs lack them, and for a
    flow conditioned on the item's own keypoints (unknown at test time)."""
    kind = flow.config.condition
    if kind == "none":
        return None
    if kind == "keypoints":
        raise ValueError(
            "fit: a flow conditioned on the item's own 2.5D keypoints cannot serve as a test-time "
            "prior (the 2.5D of a test image is unknown); train it with condition image or none"
        )
    cond = inp.crops if kind == "image" else inp.archetype
    if cond is None:
        raise ValueError(
            f"fit: the flow is conditioned on {kind!r} but the inputs carry none "
            f"({'crops' if kind == 'image' else 'archetype labels, from the truth'})"
        )
    with torch.no_grad():
        return flow.encode(torch.as_tensor(cond)).to(dtype)


def fit_frames(
    inp: FitInputs,
    body,
    template,
    settings: FitSettings,
    flow=None,
    mean_map=None,
    phosa_pairs=None,
    seed: int = 0,
    progress: Callable | None = None,
    desc: str = "fit",
) -> FitResult:
    """Fit ``B`` test frames with one method (see the module docstring for the parameters and phases).

    Args:
        inp: :class:`FitInputs`; body: a :class:`hoi.body.BodyModel`; template: the category's object template.
        flow: the category's :class:`hoi.flow.HOIFlow` (needed when the method uses the prior), frozen here.
        mean_map: the category's :class:`hoi.occlusion.MeanOcclusion` (needed for the contact loss).
        phosa_pairs: ``[(body part indices, object region indices)]`` for PHOSA's fine interaction loss.
        progress: called with a dict of losses every ``settings.log_every`` steps.
        desc: what the progress bar or log lines (:mod:`hoi.progress`) call this fit.
    Returns:
        :class:`FitResult`.
    """
    t0 = time.perf_counter()
    c = settings
    if c.uses_prior and flow is None:
        raise ValueError("fit: this method uses the prior (lambda_prior > 0) but no flow was given")
    if c.uses_contact and mean_map is None:
        raise ValueError("fit: this method uses the contact loss (lambda_contact > 0) but no mean occlusion map")
    torch.manual_seed(seed)
    features = None
    if flow is not None and c.uses_prior:
        flow.eval()
        for p in flow.parameters():
            p.requires_grad_(False)
        features = condition_features(flow, inp, body.dtype)
    params = _Params(inp, body.dtype)
    objective = Objective(inp, body, template, c, flow=flow, features=features, phosa_pairs=phosa_pairs)
    history: list = []
    init = initial_estimate(inp, body.dtype)
    bar = Progress(c.steps_object + c.steps_relative + c.steps_all, f"{desc} ({len(inp)} frames)", unit="step")
    _run(params, objective, 1, c.steps_object, c.lr, history, progress, 0, bar)

    counts = np.zeros((len(inp), 2), np.int64)
    with torch.no_grad():
        st = params.state()
        if c.uses_contact:
            out = body(params.betas, params.body_pose)
            vo = posed_object(objective.obj_verts, st)
            bi, bw, oi, ow, counts = contact_candidates_for(
                inp,
                out.vertices.double().numpy(),
                vo.double().numpy(),
                st["cam_R"].double().numpy(),
                st["cam_T"].double().numpy(),
                body.faces.numpy(),
                template.faces,
                mean_map,
                c.eta,
                c.max_contact_candidates,
            )
            objective.set_contact(*_pad(bi, bw, body.dtype), *_pad(oi, ow, body.dtype))
        if c.uses_prior:
            params.cameras = torch.nn.Parameter(
                draw_virtual_cameras(flow, features, len(inp), c.virtual_cameras, seed).to(body.dtype)
            )
    _run(params, objective, 2, c.steps_relative, c.lr, history, progress, c.steps_object, bar)
    _run(params, objective, 3, c.steps_all, c.lr, history, progress, c.steps_object + c.steps_relative, bar)
    bar.close()

    with torch.no_grad():
        final = {k: v.detach().double().numpy() for k, v in objective(params, 3).items()}
        st = params.state()
    npy = lambda x: x.detach().double().numpy()  # noqa: E731
    return FitResult(
        betas=npy(params.betas),
        body_pose=npy(params.body_pose),
        cam_R=npy(st["cam_R"]),
        cam_T=npy(st["cam_T"]),
        obj_R=npy(st["R_rel"]),
        obj_t=npy(st["t_rel"]),
        obj_scale=npy(st["s"]),
        init=init,
        losses=final,
        contact_candidates=counts,
        virtual_cameras=npy(params.cameras) if c.uses_prior else None,
        history=history,
        seconds=time.perf_counter() - t0,
    )
