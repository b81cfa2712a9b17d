"""Object 6D pose from part-labelled 2D clicks (paper, supplementary "Solve the 6D Pose").

The annotator clicks points ``x_2D`` on the outline of the object's parts and labels each with
its part ``l``; the paper solves

    R*, t* = argmin_{R, t}  sum_{(x_2D, l)}  min_{x_3D in P_l} || Pi(s R x_3D + t) - x_2D ||^2      (*)

in the camera frame (OpenCV pinhole ``Pi(X) = (fx X/Z + cx, fy Y/Z + cy)``, pixel centres at
``+0.5``; ``X_cam = s V R^T + t`` for template vertices ``V``, docs/conventions.md), ``P_l`` the 3D points of
part ``l`` and ``s`` the given relative scale.

How it is solved here
---------------------
1. **Point stage: the paper's objective (*)**. ``P_l`` = the part's template vertices plus points
   along its mesh edges every ``point_spacing`` metres (long edges are the polygonal silhouette
   generators; see :func:`part_point_sets`). Levenberg-Marquardt with nearest-point re-matching
   every iteration (the hard ``min`` is piecewise smooth; its gradient is that of the current
   arg-min), first with plain squares, then (``robust=True``) with a graduated Geman-McClure
   ``rho(d2) = sigma^2 d2 / (sigma^2 + d2)`` (``sigma = 4, 2, 1 x sigma_px``), run both from the
   L2 solutions and from the raw starts (gross mis-clicks can drag the L2 solution out of the
   right basin). Update
   ``R <- Exp(w) R`` (rotation about the object origin, camera axes), ``t <- t + dt``; analytic
   Jacobians; all start candidates of all frames are solved together in torch (float64).
2. **Contour stage** (``refine="contour"``, the default). (*) lets a click match *any* point of
   its part -- including interior points -- so it has a flat valley of poses (several degrees
   wide for a racket or a violin, measured) whose projections merely *cover* the clicks; and
   clicks, being on the outline, are only explained exactly by the outline. So the pose is then
   refined ICP-style against the outline the annotator sees: render the object at the current
   pose (:func:`hoi.render.rasterize`, in a window around the object), take each part's visible
   region edge pixels (region pixels with a 4-neighbour outside it -- the definition
   :func:`hoi.synth.clicks.simulate_part_clicks` clicks on; the image/window border is not an
   edge), match each click to the nearest edge pixel of its part, back-project that pixel to its
   3D template point (face id + barycentrics), solve the LM with these fixed correspondences,
   re-render, repeat (``contour_iters`` rounds; the pose with the lowest contour cost is kept).
   The residual is point-to-line: only its component along the outline normal at the matched
   pixel counts (the click may slide along the outline; normals from the gradient of the blurred
   part mask) -- measured, this takes the violin's clean-click error from ~5 to ~0.5 degrees.
   A click whose part shows no edge at the current pose keeps its point-stage match
   (point-to-point). It runs from the ``contour_starts`` best distinct point-stage solutions and
   from the raw init; the lowest contour cost wins. Only the
   object is rendered: clicks on boundaries with an occluder the solver does not know (the
   person) are matched to the nearest outline of their part, and the robust loss limits them.

Starts (all solved together):

* the detector's estimate ``(init_R, init_t)`` and its symmetric alternatives
  ``init_R @ S_g`` over the finite symmetry group (for an ambiguous object -- e.g. a skateboard
  whose nose/tail the annotator may have labelled either way -- the twins have different costs
  under the part labels and the better one is kept; where the symmetry maps every part label to
  itself the twins are equivalent and poses must be compared with
  :func:`hoi.objects.rotation_error_deg`);
* ``n_restarts`` local restarts: the init rotated by ``restart_deg`` about +-x, +-y, +-z of the
  camera (a check against a local minimum of the nearest-point matching);
* ``depth_restarts``: the init (and twins) moved along its ray to ``0.75x`` and ``1.33x`` the
  depth (the detector's depth is its least reliable output; a wrong depth is a local minimum of
  the outline fit);
* with no usable init (``init_R`` / ``init_t`` None or non-finite, ``det(R) != 1``, or
  ``t_z <= 0``): ``n_global`` rotations spread over SO(3) (super-Fibonacci), each with the
  translation guessed from the clicks (the centroid's ray, at the depth where the object's size
  spans the clicks) -- the "no usable init" path (a PnP solve would need correspondences that
  part labels do not give).

Continuous symmetries (bat, barbell) leave the rotation about the axis free: LM's damping keeps
it at the start value. Spherical objects (basketball): the rotation stays at the init (it is
unobservable); only ``t`` is solved. Depth is weakly observable from the clicks of a small
object: it is fixed by the clicks' spread against the object's metric size, i.e. by ``scale``.

Video (batched) solve: :func:`solve_object_poses` solves ``B`` frames at once. With
``smooth_weight > 0``, consecutive frames are first picked among (near-)equivalent symmetric
solutions to agree, then refined jointly with the temporal term

    smooth_weight * sum_b  mean_k || (f / z) (X_{b,k} - X_{b+1,k}) ||^2,

``X_{b,k} = s_b R_b a_k + t_b`` for the 8 corners ``a_k`` of the template's bounding box and
``f / z`` the mean focal over the mean depth: the term is in pixels^2 like the clicks (weight 1
makes one pixel of implied motion of the corners cost as much as one pixel^2 of one click). It
constrains the depth jitter that the clicks leave. The joint LM system is block tridiagonal and
is solved by block Thomas elimination (linear in ``B``).

Too few clicks: a frame with fewer than ``min_clicks`` (default 3) valid clicks is returned at
its init with ``converged=False`` and takes no part in the smoothing (its neighbours are not tied
to it); if it also has no usable init, ``ValueError``. Padding rows (a NaN coordinate or a
negative / NaN label) are ignored; a finite click whose label is ``>= len(template.part_names)``
raises ``ValueError``.

Not modelled: articulation (the bicycle's steering is solved as the rest-pose template);
occluders (no person mask is used: clicks where the person covers the object are matched to the
part's own outline, the robust loss limits them); mislabelled clicks beyond what the robust loss
absorbs; the point stage's objective (*) is itself fooled by gross outliers on thin objects (a
violin with 3 of 24 clicks 40 px off prefers a 35-degree-off pose, measured).

Cost: about 0.28 s of one CPU core per frame with an init (36 starts for a 2-fold symmetric
object; the default world's cello, 120 frames, measured: 0.43 s before the nearest-point and
edge-pixel searches and the z-buffer scan became numba kernels with the same roundings; about 10%
less again since the solver runs in ``torch.inference_mode``, measured on 10 of the captured calls
alternated), ~1-2 s without one (96 global starts; not re-measured); the torch work runs on one
thread (``num_threads``).

Public API::

    ObjectPoseFit      # R, t, residual_px, residual_px_init, n_clicks, converged, iterations
    solve_object_pose(clicks (M,3), template, K (4,), init_R=None, init_t=None, scale=1.0, **opts) -> ObjectPoseFit
    solve_object_poses(clicks (B,M,3), template, K (B,4)|(4,), init_R (B,3,3)|None, init_t (B,3)|None,
                       scale (B,)|float, smooth_weight=0.0, **opts) -> ObjectPoseFit  (leading B on every field)
    click_residuals(clicks (...,M,3), template, K, R, t, scale=1.0) -> (..., M)  objective (*) per click, px
    click_objective(clicks, template, K, R, t, scale=1.0, robust=False, sigma_px=8.0) -> (...)  sum of rho(d^2)
    contour_residuals(clicks (M,3), template, K, R, t, scale=1.0, image_size=None, point_to_line=False) -> (M,)  px
    part_point_sets(template, point_spacing=None) -> (points (N,3), point_part (N,))
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
from numba import njit

from hoi.geometry.rotations import axis_angle_to_matrix
from hoi.objpose.protocol import ClickProtocol, annotation_keypoints
from hoi.render import rasterize

__all__ = [
    "ObjectPoseFit",
    "click_objective",
    "click_residuals",
    "contour_residuals",
    "part_point_sets",
    "solve_object_pose",
    "solve_object_poses",
]

_DT = torch.float64
_SPACING_FRAC = 0.03  # default point spacing along mesh edges, fraction of typical_size
_MATCH_BLOCK = 4_000_000  # elements per nearest-point block
_WINDOW_MARGIN = 3  # px around the projected object in the contour render


@dataclass(frozen=True)
class ObjectPoseFit:
    """Result of :func:`solve_object_pose` (scalars, ``(3, 3)``, ``(3,)``) or of
    :func:`solve_object_poses` (every field with a leading frame axis ``B``).

    Attributes:
        R: object rotation in the camera frame (``X_cam = s V R^T + t``).
        t: object translation in the camera frame, metres.
        residual_px: RMS over the valid clicks of the paper's per-click distance (*)
            ``min_{x in P_l} ||Pi(s R x + t) - x_2D||`` at the solution (NaN with no clicks).
        residual_px_init: the same at the given init (NaN without a usable init).
        n_clicks: number of valid clicks.
        converged: the solver met its stopping tolerances (False when left at the init for too
            few clicks, or when an iteration cap was hit).
        iterations: LM iterations spent on the winning start (all stages).
    """

    R: np.ndarray
    t: np.ndarray
    residual_px: np.ndarray | float
    residual_px_init: np.ndarray | float
    n_clicks: np.ndarray | int
    converged: np.ndarray | bool
    iterations: np.ndarray | int


# ----------------------------------------------------------------------------- point sets
@lru_cache(maxsize=64)
def _part_points_cached(template, spacing: float):
    V = np.asarray(template.vertices, dtype=np.float64)
    F = np.asarray(template.faces, dtype=np.int64)
    fp = np.asarray(template.face_part, dtype=np.int64)
    pts = [V]
    part = [np.asarray(template.vertex_part, dtype=np.int64)]
    if spacing > 0 and len(F):
        e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        key = np.unique(np.concatenate([e, np.tile(fp, 3)[:, None]], axis=1), axis=0)
        a, b = V[key[:, 0]], V[key[:, 1]]
        n_extra = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / spacing).astype(np.int64) - 1, 0)
        sel = np.flatnonzero(n_extra)
        if len(sel):
            rep = np.repeat(sel, n_extra[sel])
            starts = np.cumsum(n_extra[sel]) - n_extra[sel]
            k = np.arange(len(rep)) - np.repeat(starts, n_extra[sel]) + 1  # 1 .. n on each edge
            frac = (k / (n_extra[rep] + 1.0))[:, None]
            pts.append(a[rep] + frac * (b[rep] - a[rep]))
            part.append(key[rep, 2])
    P = np.concatenate(pts)
    L = np.concatenate(part)
    P.setflags(write=False)
    L.setflags(write=False)
    return P, L


def part_point_sets(template, point_spacing: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The 3D point sets ``P_l`` of the objective (*), template frame (before ``scale``).

    The template vertices plus, on every mesh edge longer than ``point_spacing`` (metres;
    default ``0.03 * template.typical_size``; 0 disables), evenly spaced interior points
    labelled with the part of the adjacent face (an edge between two parts' faces is added to
    both). Returns ``points (N, 3)`` float64 and ``point_part (N,)`` int64 (read-only, cached).
    """
    if point_spacing is None:
        point_spacing = _SPACING_FRAC * float(template.typical_size)
    return _part_points_cached(template, float(point_spacing))


class _Problem:
    """The template's point sets (grouped by part), mesh and symmetry as tensors."""

    def __init__(self, template, point_spacing, protocol: ClickProtocol | None = None):
        if protocol is not None and protocol.kind == "keypoints":
            pts, lab = annotation_keypoints(template, protocol.per_part)  # the paper's P_l: the part's keypoints
        else:
            pts, lab = part_point_sets(template, point_spacing)
        self.n_parts = len(template.part_names)
        order = np.argsort(lab, kind="stable")  # points grouped by part
        self.points = torch.as_tensor(np.array(pts[order]), dtype=_DT)
        self.points32 = self.points.to(torch.float32)
        bounds = np.searchsorted(lab[order], np.arange(self.n_parts + 1))
        self.bounds = np.ascontiguousarray(bounds, dtype=np.int64)  # (n_parts + 1,): part p is bounds[p]..bounds[p+1]
        lo, hi = template.vertices.min(0), template.vertices.max(0)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        self.corners = torch.as_tensor(corners, dtype=_DT)
        self.spherical = bool(template.symmetry.spherical)
        self.sym_rotations = np.array(template.symmetry.rotations)
        self.size = float(template.typical_size)
        self.V = np.asarray(template.vertices, dtype=np.float64)
        self.F = np.asarray(template.faces, dtype=np.int64)
        self.face_part = np.asarray(template.face_part, dtype=np.int64)


class _Data:
    """Per-row inputs (a row is one start candidate of one frame)."""

    def __init__(self, s, K, uv, lab, valid, metric=None):
        self.s, self.K, self.uv, self.lab, self.valid = s, K, uv, lab, valid
        self.metric = metric  # None, or (N, M, 2, 2) per-click residual metric (point-to-line: n n^T)

    def take(self, idx) -> _Data:
        return _Data(
            self.s[idx],
            self.K[idx],
            self.uv[idx],
            self.lab[idx],
            self.valid[idx],
            None if self.metric is None else self.metric[idx],
        )

    def __len__(self):
        return int(self.s.shape[0])


# ----------------------------------------------------------------------------- inputs
def _clicks_tensor(clicks, n_parts: int):
    """``(..., M, 3)`` -> uv ``(..., M, 2)`` (0 where invalid), label ``(..., M)`` long, valid mask."""
    c = torch.as_tensor(np.array(clicks, dtype=np.float64), dtype=_DT)
    if c.ndim < 2 or c.shape[-1] != 3:
        raise ValueError(f"clicks must have shape (..., M, 3) rows [u, v, part], got {tuple(c.shape)}")
    uv, lab = c[..., :2], c[..., 2]
    valid = torch.isfinite(uv).all(-1) & torch.isfinite(lab) & (lab >= 0)
    labl = torch.where(valid, lab, torch.zeros_like(lab)).round().long()
    if bool((valid & (labl >= n_parts)).any()):
        raise ValueError(f"click part label {int(labl[valid].max())} out of range for a template with {n_parts} parts")
    uv = torch.where(valid[..., None], uv, torch.zeros_like(uv))
    return uv, labl, valid


def _intrinsics(K, B: int) -> torch.Tensor:
    if hasattr(K, "fx") and hasattr(K, "cy"):
        K = [K.fx, K.fy, K.cx, K.cy]
    k = torch.as_tensor(np.array(K, dtype=np.float64), dtype=_DT)
    if k.shape[-1] != 4 or k.ndim > 2 or (k.ndim == 2 and k.shape[0] != B):
        raise ValueError(f"K must be (fx, fy, cx, cy) with shape (4,) or ({B}, 4), got {tuple(k.shape)}")
    if not bool(torch.isfinite(k).all()) or bool((k[..., :2] <= 0).any()):
        raise ValueError("K must be finite with positive focal lengths")
    return k.expand(B, 4).clone()


def _skew(p: torch.Tensor) -> torch.Tensor:
    x, y, z = p.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], -1).reshape(p.shape + (3,))


def _fibonacci_rotations(n: int) -> np.ndarray:
    """``(n, 3, 3)`` rotations spread over SO(3) (super-Fibonacci spirals, Alexa 2022)."""
    from scipy.spatial.transform import Rotation

    phi, psi = np.sqrt(2.0), 1.533751168755204288118041
    s = np.arange(n) + 0.5
    r, R = np.sqrt(s / n), np.sqrt(1.0 - s / n)
    a, b = 2 * np.pi * s / phi, 2 * np.pi * s / psi
    q = np.stack([r * np.sin(a), r * np.cos(a), R * np.sin(b), R * np.cos(b)], 1)  # x y z w
    return Rotation.from_quat(q).as_matrix()


def _project(X, K):
    z = X[..., 2].clamp_min(1e-6)
    return torch.stack(
        [K[:, None, 0] * X[..., 0] / z + K[:, None, 2], K[:, None, 1] * X[..., 1] / z + K[:, None, 3]], -1
    )


def _pose_points(X_obj, R, t, s):
    """Template-frame ``X_obj (N, M, 3)`` -> camera frame."""
    return s[:, None, None] * (X_obj @ R.transpose(-1, -2)) + t[:, None, :]


def _rho(d2, sigma2):
    """Geman-McClure on squared distances (``sigma2 = inf``: plain squares)."""
    if not np.isfinite(sigma2):
        return d2
    return sigma2 * d2 / (sigma2 + d2)


def _weight(d2, sigma2):
    if not np.isfinite(sigma2):
        return torch.ones_like(d2)
    return (sigma2 / (sigma2 + d2)) ** 2


# ----------------------------------------------------------------------------- matching
@njit(cache=True, error_model="numpy")
def _nearest_part_points(E, s, t, K, cu, cv, lab, valid, bounds, row0, idx):
    """Objective (*)'s search in float32: project the points of each part a row's valid clicks use and take
    each click's nearest.

    ``E (P, n, 3)`` float32 rotated template points ``R x`` of rows ``row0 .. row0 + n`` (grouped by part:
    part ``p`` is ``bounds[p] .. bounds[p + 1]``, ``bounds (n_parts + 1,)`` int64); ``s (N,)``, ``t (N, 3)``,
    ``K (N, 4)`` float32 scales, translations, intrinsics; ``cu, cv (N, M)`` float32 clicks, ``lab (N, M)``
    int64 parts, ``valid (N, M)`` bool. Writes the point index into ``idx (N, M)`` int64 for the valid clicks
    of rows ``row0 .. row0 + n`` whose part has points (others are left alone).

    Every value is rounded after each operation as in the elementwise float32 torch expressions
    ``X = s R x + t``, ``z = max(X_z, 1e-6)`` (NaN kept), ``pu = fx X_x / z + cx`` (``pv`` alike),
    ``du * du + dv * dv`` (``du = click - point``), and the first minimum wins (a NaN counts as the
    minimum), as ``torch.argmin``.
    """
    n, M = E.shape[1], cu.shape[1]
    n_parts = bounds.shape[0] - 1
    width = 0
    for p in range(n_parts):
        width = max(width, bounds[p + 1] - bounds[p])
    pu = np.empty(width, dtype=np.float32)
    pv = np.empty(width, dtype=np.float32)
    z_min = np.float32(1e-6)
    for r in range(n):
        g = row0 + r
        sg, tx, ty, tz = s[g], t[g, 0], t[g, 1], t[g, 2]
        fx, fy, cx, cy = K[g, 0], K[g, 1], K[g, 2], K[g, 3]
        for p in range(n_parts):
            a, b = bounds[p], bounds[p + 1]
            if b <= a:
                continue
            projected = False
            for m in range(M):
                if not valid[g, m] or lab[g, m] != p:
                    continue
                if not projected:
                    for j in range(a, b):
                        x = sg * E[j, r, 0] + tx
                        y = sg * E[j, r, 1] + ty
                        z = sg * E[j, r, 2] + tz
                        if z < z_min:
                            z = z_min
                        pu[j - a] = fx * x / z + cx
                        pv[j - a] = fy * y / z + cy
                    projected = True
                idx[g, m] = a + _first_nearest(cu[g, m], cv[g, m], pu, pv, b - a)


@njit(cache=True, error_model="numpy")
def _first_nearest(u, v, pu, pv, n):
    """Index in ``0 .. n - 1`` (``n >= 1``) of the point ``(pu[j], pv[j])`` nearest to ``(u, v)`` by
    ``du * du + dv * dv`` (``du = u - pu[j]``), each operation rounded in the inputs' dtype, the first
    minimum winning and a NaN counting as the minimum, as ``torch.argmin`` and ``np.argmin``."""
    best = 0
    du = u - pu[0]
    dv = v - pv[0]
    dmin = du * du + dv * dv
    if dmin == dmin:  # not NaN
        for j in range(1, n):
            du = u - pu[j]
            dv = v - pv[j]
            d = du * du + dv * dv
            if d < dmin:
                dmin, best = d, j
            elif d != d:
                return j
    return best


@njit(cache=True, error_model="numpy")
def _nearest_pixels(c, pu, pv):
    """``(k,)`` int64: for each click ``c (k, 2)`` the index of its nearest pixel centre ``(pu, pv)``
    (``(E,)`` each, float64, ``E >= 1``): :func:`_first_nearest`, which rounds as numpy's
    ``((c[:, None] - pix[None]) ** 2).sum(-1)`` and picks as its ``argmin(1)``."""
    out = np.zeros(c.shape[0], dtype=np.int64)
    for i in range(c.shape[0]):
        out[i] = _first_nearest(c[i, 0], c[i, 1], pu, pv, pu.shape[0])
    return out


def _match_points(prob: _Problem, R, t, D: _Data):
    """Objective (*): the nearest point of each click's part. Returns ``d2 (N, M)``, ``X_obj (N, M, 3)``.

    The search runs in float32 (:func:`_nearest_part_points`, on the rotated points of one GEMM per
    block of rows); the returned distances are recomputed in float64 at the matched points."""
    N, M = D.lab.shape
    idx = np.zeros((N, M), dtype=np.int64)
    P = prob.points32
    R32 = R.to(torch.float32)
    s32, t32, K32 = (np.ascontiguousarray(x.to(torch.float32).numpy()) for x in (D.s, t, D.K))
    uv32 = D.uv.to(torch.float32).numpy()
    cu, cv = np.ascontiguousarray(uv32[..., 0]), np.ascontiguousarray(uv32[..., 1])
    lab = np.ascontiguousarray(D.lab.numpy())
    val = np.ascontiguousarray(D.valid.numpy())
    step = max(1, _MATCH_BLOCK // max(1, 4 * P.shape[0]))
    for a in range(0, N, step):
        b = min(N, a + step)
        E = torch.einsum("pj,nij->npi", P, R32[a:b])  # (n, P, 3), a view of one (P, 3 n) GEMM
        _nearest_part_points(
            np.ascontiguousarray(E.permute(1, 0, 2).numpy()), s32, t32, K32, cu, cv, lab, val, prob.bounds, a, idx
        )
    X_obj = prob.points[torch.from_numpy(idx)]
    return _fixed_d2(X_obj, R, t, D), X_obj


def _fixed_d2(X_obj, R, t, D: _Data):
    r = _project(_pose_points(X_obj, R, t, D.s), D.K) - D.uv
    d2 = (r**2).sum(-1) if D.metric is None else torch.einsum("nmi,nmij,nmj->nm", r, D.metric, r)
    return torch.where(D.valid, d2, torch.zeros_like(d2))


def _edge_pixels(region: np.ndarray) -> np.ndarray:
    """Region pixels with a 4-neighbour outside the region; the array border is not an edge
    (the same rule as :func:`hoi.synth.clicks.edge_pixels`)."""
    p = np.pad(region, 1, mode="edge")
    return region & ~(p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:])


def _match_contour(prob: _Problem, R, t, D: _Data, X_fallback, image_size, point_to_line=True):
    """Contour correspondences: each click's nearest edge pixel of its part in a render at the
    current pose, back-projected to the template. Clicks whose part shows no edge keep
    ``X_fallback``. Returns ``X_obj (N, M, 3)``, ``hit (N, M)`` bool and the residual metric
    ``(N, M, 2, 2)``: ``n n^T`` for the outline normal ``n`` at the matched pixel (point-to-line;
    the click may slide along the outline), the identity for point-to-point clicks."""
    Rn, tn, sn, Kn = R.numpy(), t.numpy(), D.s.numpy(), D.K.numpy()
    uvn, labn, valn = D.uv.numpy(), D.lab.numpy(), D.valid.numpy()
    X_obj = X_fallback.clone().numpy()
    hit = np.zeros(valn.shape, dtype=bool)
    metric = np.broadcast_to(np.eye(2), valn.shape + (2, 2)).copy()
    for n in range(len(D)):
        if not valn[n].any():
            continue
        Vc = sn[n] * prob.V @ Rn[n].T + tn[n]
        front = Vc[:, 2] > 1e-3
        if not front.any():
            continue
        fx, fy, cx, cy = Kn[n]
        u = fx * Vc[front, 0] / Vc[front, 2] + cx
        v = fy * Vc[front, 1] / Vc[front, 2] + cy
        c = uvn[n][valn[n]]
        span = np.maximum(c.max(0) - c.min(0), 10.0)
        lo = np.maximum([u.min(), v.min()], c.min(0) - span) - _WINDOW_MARGIN
        hi = np.minimum([u.max(), v.max()], c.max(0) + span) + _WINDOW_MARGIN
        if image_size is not None:
            lo = np.maximum(lo, 0.0)
            hi = np.minimum(hi, np.asarray(image_size, dtype=np.float64))
        x0, y0 = int(np.floor(lo[0])), int(np.floor(lo[1]))
        x1, y1 = int(np.ceil(hi[0])), int(np.ceil(hi[1]))
        if x1 - x0 < 2 or y1 - y0 < 2 or (x1 - x0) * (y1 - y0) > 16_000_000:
            continue
        fr = rasterize([(Vc, prob.F)], fx, fy, cx - x0, cy - y0, x1 - x0, y1 - y0)
        m = fr.instance_id == 0
        labels = np.full(m.shape, -1, dtype=np.int64)
        labels[m] = prob.face_part[fr.face_id[m]]
        for p in np.unique(labn[n][valn[n]]):
            region = labels == p
            rows, cols = np.nonzero(_edge_pixels(region))
            if len(rows) == 0:
                continue
            ms = np.flatnonzero(valn[n] & (labn[n] == p))
            j = _nearest_pixels(np.ascontiguousarray(uvn[n][ms]), cols + 0.5 + x0, rows + 0.5 + y0)
            fid = fr.face_id[rows[j], cols[j]]
            bary = fr.bary[rows[j], cols[j]].astype(np.float64)
            X_obj[n, ms] = np.einsum("kc,kcd->kd", bary, prob.V[prob.F[fid]])
            hit[n, ms] = True
            if point_to_line:
                nrm = _outline_normals(region, rows[j], cols[j])
                ok = np.isfinite(nrm).all(1)
                metric[n, ms[ok]] = nrm[ok, :, None] * nrm[ok, None, :]
    return torch.as_tensor(X_obj, dtype=_DT), torch.as_tensor(hit), torch.as_tensor(metric, dtype=_DT)


def _outline_normals(region: np.ndarray, rows, cols) -> np.ndarray:
    """``(k, 2)`` unit outline normals ``(n_u, n_v)`` of a binary region at pixels ``(rows, cols)``
    (gradient of the Gaussian-blurred mask); NaN where the gradient vanishes."""
    import cv2

    b = cv2.GaussianBlur(region.astype(np.float32), (0, 0), 1.0)
    gx = cv2.Sobel(b, cv2.CV_32F, 1, 0, ksize=3)[rows, cols]
    gy = cv2.Sobel(b, cv2.CV_32F, 0, 1, ksize=3)[rows, cols]
    g = np.stack([gx, gy], 1).astype(np.float64)
    nrm = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(nrm > 1e-4, g / np.maximum(nrm, 1e-12), np.nan)


# ----------------------------------------------------------------------------- LM
def _normal_equations(X_obj, R, t, D: _Data, d2, sigma2):
    """Weighted normal equations ``H (N,6,6)``, ``g (N,6)`` of the click term at fixed points."""
    p = D.s[:, None, None] * (X_obj @ R.transpose(-1, -2))  # rotated, scaled
    X = p + t[:, None, :]
    z = X[..., 2].clamp_min(1e-6)
    fx, fy = D.K[:, None, 0], D.K[:, None, 1]
    r = _project(X, D.K) - D.uv
    zero = torch.zeros_like(z)
    Jp = torch.stack(
        [
            torch.stack([fx / z, zero, -fx * X[..., 0] / z**2], -1),
            torch.stack([zero, fy / z, -fy * X[..., 1] / z**2], -1),
        ],
        -2,
    )  # (N,M,2,3)
    Jpose = torch.cat([-_skew(p), torch.eye(3, dtype=_DT).expand(p.shape[:-1] + (3, 3))], -1)  # (N,M,3,6)
    J = Jp @ Jpose
    w = _weight(d2, sigma2) * D.valid.to(_DT)
    if D.metric is None:
        return torch.einsum("nmia,nm,nmib->nab", J, w, J), torch.einsum("nmia,nm,nmi->na", J, w, r)
    WJ = D.metric @ J
    return torch.einsum("nmia,nm,nmib->nab", J, w, WJ), torch.einsum("nmia,nm,nmi->na", WJ, w, r)


def _fix_rotation(H, g, U=None):
    """Spherical objects: freeze the rotation block."""
    H[..., :3, :] = 0.0
    H[..., :, :3] = 0.0
    H[..., 0, 0] = H[..., 1, 1] = H[..., 2, 2] = 1.0
    g[..., :3] = 0.0
    if U is not None:
        U[..., :3, :] = 0.0
        U[..., :, :3] = 0.0


def _apply(R, t, delta):
    return axis_angle_to_matrix(delta[:, :3]) @ R, t + delta[:, 3:]


def _lm_independent(prob, R, t, D: _Data, sigma2, iters, tol, X_fixed=None):
    """LM with one damping per row. ``X_fixed`` None: re-match objective (*) every iteration;
    else fixed correspondences. Returns R, t, cost, iterations, converged."""
    N = len(D)
    R, t = R.clone(), t.clone()

    def match(rows, Rx, tx):
        Dx = D.take(rows)
        if X_fixed is None:
            return _match_points(prob, Rx, tx, Dx)
        return _fixed_d2(X_fixed[rows], Rx, tx, Dx), X_fixed[rows]

    allr = torch.arange(N)
    d2, X_obj = match(allr, R, t)
    cost = _rho(d2, sigma2).sum(-1)
    lam = torch.full((N,), 1e-3, dtype=_DT)
    its = torch.zeros(N, dtype=torch.long)
    done = torch.zeros(N, dtype=torch.bool)
    conv = torch.zeros(N, dtype=torch.bool)
    eye = torch.eye(6, dtype=_DT)
    for _ in range(int(iters)):
        act = torch.nonzero(~done, as_tuple=True)[0]
        if len(act) == 0:
            break
        its[act] += 1
        Da = D.take(act)
        H, g = _normal_equations(X_obj[act], R[act], t[act], Da, d2[act], sigma2)
        if prob.spherical:
            _fix_rotation(H, g)
        diag = torch.diagonal(H, dim1=-2, dim2=-1).clamp_min(1e-12)
        A = H + lam[act, None, None] * torch.diag_embed(diag) + 1e-9 * diag.mean(-1)[:, None, None] * eye
        delta = -torch.linalg.solve(A, g[..., None])[..., 0]
        Rn, tn = _apply(R[act], t[act], delta)
        d2n, Xn = match(act, Rn, tn)
        cn = _rho(d2n, sigma2).sum(-1)
        c0 = cost[act]
        ok = torch.isfinite(cn) & (cn <= c0) & (tn[:, 2] > 0)
        oka = act[ok]
        R[oka], t[oka], d2[oka], X_obj[oka], cost[oka] = Rn[ok], tn[ok], d2n[ok], Xn[ok], cn[ok]
        lam[act] = torch.where(ok, lam[act] / 3.0, lam[act] * 6.0).clamp(1e-9, 1e12)
        # stop: a small accepted improvement, a perfect fit, or hopeless damping
        small = ok & ((c0 - cn) <= tol * c0 + 1e-12)
        perfect = ok & (cn <= 1e-12 * Da.valid.sum(-1).clamp_min(1))
        stuck = ~ok & (lam[act] >= 1e10)
        fin = small | perfect | stuck
        conv[act[fin]] = True
        done[act[fin]] = True
    return R, t, cost, its, conv


def _smooth_setup(prob, t, D: _Data, frame_ok, smooth_weight):
    zbar = t[frame_ok, 2].mean().clamp_min(1e-3)
    fbar = 0.5 * (D.K[frame_ok, 0] + D.K[frame_ok, 1]).mean()
    return float(smooth_weight) * float(fbar / zbar) ** 2 / prob.corners.shape[0]


def _smooth_cost(prob, R, t, s, c2, pair_ok):
    X = s[:, None, None] * (prob.corners[None] @ R.transpose(-1, -2)) + t[:, None]
    e = (X[:-1] - X[1:]) * pair_ok[:, None, None].to(_DT)
    return c2 * (e**2).sum()


def _smooth_terms(prob, R, t, s, c2, pair_ok):
    """Normal-equation blocks of the temporal term: ``Daa, Dbb, Uab (B-1,6,6)``, ``ga, gb (B-1,6)``."""
    p = s[:, None, None] * (prob.corners[None] @ R.transpose(-1, -2))  # (B, 8, 3)
    e = ((p + t[:, None])[:-1] - (p + t[:, None])[1:]) * pair_ok[:, None, None].to(_DT)
    Jpose = torch.cat([-_skew(p), torch.eye(3, dtype=_DT).expand(p.shape[:-1] + (3, 3))], -1)
    Ja, Jb = Jpose[:-1], Jpose[1:]
    m = pair_ok.to(_DT)[:, None, None] * c2
    Daa = torch.einsum("bkia,bkic->bac", Ja, Ja) * m
    Dbb = torch.einsum("bkia,bkic->bac", Jb, Jb) * m
    Uab = -torch.einsum("bkia,bkic->bac", Ja, Jb) * m
    ga = torch.einsum("bkia,bki->ba", Ja, e) * m[:, :, 0]
    gb = -torch.einsum("bkia,bki->ba", Jb, e) * m[:, :, 0]
    return Daa, Dbb, Uab, ga, gb


def _block_tridiag_solve(D, U, g):
    """Solve the symmetric block-tridiagonal system: diagonal ``D (B,6,6)``, upper ``U (B-1,6,6)``."""
    B = D.shape[0]
    Dp, gp = [D[0]], [g[0]]
    for b in range(1, B):
        Mb = torch.linalg.solve(Dp[b - 1], U[b - 1]).transpose(-1, -2)  # U^T D'^-1
        Dp.append(D[b] - Mb @ U[b - 1])
        gp.append(g[b] - Mb @ gp[b - 1])
    x = [None] * B
    x[B - 1] = torch.linalg.solve(Dp[B - 1], gp[B - 1])
    for b in range(B - 2, -1, -1):
        x[b] = torch.linalg.solve(Dp[b], gp[b] - U[b] @ x[b + 1])
    return torch.stack(x)


def _lm_joint(prob, R, t, D: _Data, frame_ok, sigma2, c2, iters, tol, X_fixed=None):
    """LM over all frames at once (clicks + temporal term), one damping. Returns R, t, cost, its, conv."""
    R, t = R.clone(), t.clone()
    pair_ok = frame_ok[:-1] & frame_ok[1:]
    fmask = frame_ok.to(_DT)
    off = ~frame_ok
    eye = torch.eye(6, dtype=_DT)

    def match(Rx, tx):
        if X_fixed is None:
            return _match_points(prob, Rx, tx, D)
        return _fixed_d2(X_fixed, Rx, tx, D), X_fixed

    def total(Rx, tx, d2x):
        return (_rho(d2x, sigma2).sum(-1) * fmask).sum() + _smooth_cost(prob, Rx, tx, D.s, c2, pair_ok)

    d2, X_obj = match(R, t)
    cost = total(R, t, d2)
    lam, its, conv = 1e-3, 0, False
    for _ in range(int(iters)):
        its += 1
        H, g = _normal_equations(X_obj, R, t, D, d2, sigma2)
        H, g = H * fmask[:, None, None], g * fmask[:, None]
        Daa, Dbb, Uab, ga, gb = _smooth_terms(prob, R, t, D.s, c2, pair_ok)
        H[:-1] += Daa
        H[1:] += Dbb
        g[:-1] += ga
        g[1:] += gb
        if prob.spherical:
            _fix_rotation(H, g, Uab)
        H[off] = eye  # frames outside the solve stay put
        g[off] = 0.0
        diag = torch.diagonal(H, dim1=-2, dim2=-1).clamp_min(1e-12)
        A = H + lam * torch.diag_embed(diag) + 1e-9 * diag.mean() * eye
        delta = -_block_tridiag_solve(A, Uab, g)
        delta[off] = 0.0
        Rn, tn = _apply(R, t, delta)
        d2n, Xn = match(Rn, tn)
        cn = total(Rn, tn, d2n)
        if bool(torch.isfinite(cn)) and float(cn) <= float(cost) and bool((tn[:, 2] > 0).all()):
            small = float(cost - cn) <= tol * float(cost) + 1e-12
            R, t, d2, X_obj, cost = Rn, tn, d2n, Xn, cn
            lam = max(lam / 3.0, 1e-9)
            if small:
                conv = True
                break
        else:
            lam *= 6.0
            if lam >= 1e10:
                conv = True
                break
    return R, t, cost, its, conv


def _contour_refine(prob, R, t, D: _Data, frame_ok, sigma2, c2, rounds, iters, tol, image_size):
    """ICP rounds against rendered part outlines (module docstring, step 2); ``c2 > 0``: joint
    over the frames. Keeps, per frame (joint: overall), the pose of lowest contour cost."""
    N = len(D)
    its = torch.zeros(N, dtype=torch.long)
    conv = torch.zeros(N, dtype=torch.bool)
    best_R, best_t = R.clone(), t.clone()
    best_cost = torch.full((N,), float("inf"), dtype=_DT)
    best_total = float("inf")
    pair_ok = frame_ok[:-1] & frame_ok[1:]
    active = frame_ok.clone()
    X_obj = None
    for rnd in range(int(rounds) + 1):
        rows = torch.nonzero(active, as_tuple=True)[0]
        if len(rows) == 0:
            break
        Dr = D.take(rows)
        _, X_pts = _match_points(prob, R[rows], t[rows], Dr)
        X_r, _, met_r = _match_contour(prob, R[rows], t[rows], Dr, X_pts, image_size)
        Dr.metric = met_r
        cost = _rho(_fixed_d2(X_r, R[rows], t[rows], Dr), sigma2).sum(-1)
        if c2 > 0:  # joint: one decision for all frames
            tot = float(cost.sum() + _smooth_cost(prob, R, t, D.s, c2, pair_ok))
            if np.isfinite(best_total) and not tot < best_total - 1e-9 * abs(best_total):
                conv[rows] = True
                break
            best_total, best_R, best_t = tot, R.clone(), t.clone()
            best_cost[rows] = cost
        else:
            better = cost < best_cost[rows] - 1e-9 * best_cost[rows].nan_to_num(0.0, posinf=0.0).abs()
            keep, stop = rows[better], rows[~better]
            best_cost[keep], best_R[keep], best_t[keep] = cost[better], R[keep], t[keep]
            conv[stop] = True
            active[stop] = False
            X_r, met_r = X_r[better], met_r[better]
            rows = keep
            if len(rows) == 0:
                break
        if rnd == int(rounds):
            break
        if X_obj is None:
            X_obj = torch.zeros(N, D.lab.shape[1], 3, dtype=_DT)
            metric = torch.eye(2, dtype=_DT).expand(N, D.lab.shape[1], 2, 2).clone()
        X_obj[rows], metric[rows] = X_r, met_r
        Dm = _Data(D.s, D.K, D.uv, D.lab, D.valid, metric)
        if c2 > 0:
            Rn, tn, _c, n_it, _cv = _lm_joint(prob, R, t, Dm, frame_ok, sigma2, c2, iters, tol, X_obj)
        else:
            Rr, tr, _c, n_it, _cv = _lm_independent(
                prob, R[rows], t[rows], Dm.take(rows), sigma2, iters, tol, X_obj[rows]
            )
            Rn, tn = R.clone(), t.clone()
            Rn[rows], tn[rows] = Rr, tr
        its[rows] += n_it
        moved = ((Rn[rows] - R[rows]).abs().amax((-1, -2)) > 1e-7) | (
            (tn[rows] - t[rows]).abs().amax(-1) > 1e-7 * t[rows, 2].abs()
        )
        R, t = Rn, tn
        still = rows[moved]
        conv[rows[~moved]] = True
        active[rows[~moved]] = False
        if c2 > 0 and len(still) == 0:
            break
        if c2 > 0 and len(still):
            active = frame_ok.clone()
    return best_R, best_t, best_cost, its, conv


# ----------------------------------------------------------------------------- public
def _as_rows(clicks, template, K, R, t, scale, point_spacing, protocol=None):
    prob = _Problem(template, point_spacing, None if protocol is None else protocol.for_template(template))
    clicks = np.asarray(clicks, dtype=np.float64)
    lead, M = clicks.shape[:-2], clicks.shape[-2]
    n = int(np.prod(lead)) if lead else 1
    uv, lab, valid = _clicks_tensor(clicks.reshape(n, M, 3), prob.n_parts)
    if hasattr(K, "fx"):
        K = [K.fx, K.fy, K.cx, K.cy]
    Kt = _intrinsics(np.broadcast_to(np.asarray(K, np.float64), lead + (4,)).reshape(n, 4), n)
    Rt = torch.as_tensor(np.broadcast_to(np.asarray(R, np.float64), lead + (3, 3)).reshape(n, 3, 3).copy())
    tt = torch.as_tensor(np.broadcast_to(np.asarray(t, np.float64), lead + (3,)).reshape(n, 3).copy())
    st = torch.as_tensor(np.broadcast_to(np.asarray(scale, np.float64), lead).reshape(n).copy())
    return prob, _Data(st, Kt, uv, lab, valid), Rt, tt, lead, M


def click_residuals(
    clicks, template, K, R, t, scale=1.0, point_spacing: float | None = None, protocol: ClickProtocol | None = None
) -> np.ndarray:
    """Per-click distance of the paper's objective (*), ``min_{x in P_l} ||Pi(s R x + t) - x_2D||``, px.

    ``clicks (..., M, 3)``; ``K (4,)`` or ``(..., 4)``; ``R (..., 3, 3)``; ``t (..., 3)``; ``scale``
    scalar or ``(...)``; ``protocol``: which ``P_l`` (:func:`solve_object_poses`). Returns ``(..., M)``
    float64, NaN on padding rows.
    """
    prob, D, R, t, lead, M = _as_rows(clicks, template, K, R, t, scale, point_spacing, protocol)
    d2, _ = _match_points(prob, R, t, D)
    return torch.where(D.valid, d2.sqrt(), torch.full_like(d2, float("nan"))).numpy().reshape(lead + (M,))


def click_objective(
    clicks,
    template,
    K,
    R,
    t,
    scale=1.0,
    robust: bool = False,
    sigma_px: float = 8.0,
    point_spacing: float | None = None,
    protocol: ClickProtocol | None = None,
):
    """The objective (*): sum over valid clicks of ``d^2`` (``robust``: Geman-McClure ``rho(d^2)``)."""
    d2 = np.nan_to_num(click_residuals(clicks, template, K, R, t, scale, point_spacing, protocol), nan=0.0) ** 2
    if robust:
        s2 = float(sigma_px) ** 2
        d2 = s2 * d2 / (s2 + d2)
    return d2.sum(-1)


def contour_residuals(
    clicks,
    template,
    K,
    R,
    t,
    scale=1.0,
    image_size=None,
    point_to_line: bool = False,
    point_spacing: float | None = None,
) -> np.ndarray:
    """Per-click distance (px) to the nearest rendered edge pixel centre of its part at pose
    ``(R, t)`` (``point_to_line=True``: its component along the outline normal, the contour
    stage's residual); clicks whose part shows no edge use (*). ``clicks (M, 3)`` -> ``(M,)``,
    NaN on padding rows."""
    prob, D, R, t, lead, M = _as_rows(
        np.asarray(clicks)[None],
        template,
        K,
        np.asarray(R)[None],
        np.asarray(t)[None],
        np.asarray(scale, np.float64).reshape(1),
        point_spacing,
    )
    _, X_pts = _match_points(prob, R, t, D)
    X_obj, _, metric = _match_contour(prob, R, t, D, X_pts, image_size, point_to_line=point_to_line)
    D.metric = metric
    d2 = _fixed_d2(X_obj, R, t, D).clamp_min(0.0)
    return torch.where(D.valid, d2.sqrt(), torch.full_like(d2, float("nan"))).numpy()[0]


def _distinct_best(frame, cost, R, t, k) -> np.ndarray:
    """Indices of up to ``k`` lowest-cost rows per frame, skipping near-duplicates (within 1 degree
    and 1 % of depth of a kept row)."""
    out = []
    for b in np.unique(frame):
        ids = np.flatnonzero(frame == b)
        kept = []
        for i in ids[np.argsort(cost[ids], kind="stable")]:
            dup = False
            for j in kept:
                c = (np.trace(R[i].T @ R[j]) - 1.0) / 2.0
                if c > np.cos(np.radians(1.0)) and np.linalg.norm(t[i] - t[j]) < 0.01 * abs(t[j, 2]):
                    dup = True
                    break
            if not dup:
                kept.append(i)
            if len(kept) >= max(1, k):
                break
        out += kept
    return np.asarray(out, dtype=np.int64)


def _t_from_clicks(uv, valid, K, s, size):
    """Translation guess: the clicks' centroid ray, at the depth where the object's size spans them."""
    out = np.zeros((uv.shape[0], 3))
    for b in range(uv.shape[0]):
        c = uv[b][valid[b]]
        if len(c) == 0:
            out[b] = [0.0, 0.0, 1.0]
            continue
        m = c.mean(0)
        spread = max(float(np.linalg.norm(c.max(0) - c.min(0))), 4.0)
        z = 0.5 * (K[b, 0] + K[b, 1]) * s[b] * size * 0.8 / spread
        out[b] = [(m[0] - K[b, 2]) / K[b, 0] * z, (m[1] - K[b, 3]) / K[b, 1] * z, z]
    return out


@dataclass(frozen=True)
class PoseSolveSettings:
    """The options of :func:`solve_object_poses` that travel together through its stages (its Args document
    each; the defaults are its defaults)."""

    smooth_weight: float = 0.0
    robust: bool = True
    sigma_px: float = 8.0
    refine: str = "contour"
    image_size: tuple[int, int] | None = None
    iters: int = 60
    contour_iters: int = 8
    contour_starts: int = 3
    smooth_iters: int = 40
    tol: float = 1e-7
    symmetric_init: bool = True
    n_restarts: int = 6
    restart_deg: float = 25.0
    depth_restarts: tuple[float, ...] = (0.75, 1.33)
    n_global: int = 96
    min_clicks: int = 3
    point_spacing: float | None = None
    protocol: ClickProtocol | None = None

    @property
    def sigma2(self) -> float:
        """The robust loss's ``sigma^2`` (px^2); ``inf`` (plain squares) when not ``robust``."""
        return float(self.sigma_px) ** 2 if self.robust else float("inf")


def solve_object_poses(
    clicks,
    template,
    K,
    init_R=None,
    init_t=None,
    scale=1.0,
    *,
    smooth_weight: float = 0.0,
    robust: bool = True,
    sigma_px: float = 8.0,
    refine: str = "contour",
    image_size: tuple[int, int] | None = None,
    iters: int = 60,
    contour_iters: int = 8,
    contour_starts: int = 3,
    smooth_iters: int = 40,
    tol: float = 1e-7,
    symmetric_init: bool = True,
    n_restarts: int = 6,
    restart_deg: float = 25.0,
    depth_restarts: tuple[float, ...] = (0.75, 1.33),
    n_global: int = 96,
    min_clicks: int = 3,
    point_spacing: float | None = None,
    protocol: ClickProtocol | None = None,
    num_threads: int | None = 1,
) -> ObjectPoseFit:
    """Object poses of ``B`` frames from part-labelled clicks (see the module docstring).

    Args:
        clicks: ``(B, M, 3)`` rows ``[u, v, part]``; padding rows ``[nan, nan, -1]``.
        template: the category's :class:`~hoi.objects.ObjectTemplate`.
        K: ``(4,)`` or ``(B, 4)`` ``(fx, fy, cx, cy)`` (or an :class:`~hoi.geometry.Intrinsics`).
        init_R: ``(B, 3, 3)`` detector rotations (camera frame), or None (global restarts).
        init_t: ``(B, 3)`` detector translations (camera frame, metres), or None (from the clicks).
        scale: ``(B,)`` or scalar relative object scale (template vertices are multiplied by it).
        smooth_weight: weight of the temporal term (0: frames independent).
        robust: Geman-McClure (``sigma_px``) after the L2 stage; False: the paper's plain squares.
        refine: ``"contour"`` (render-and-match outline refinement) or ``"none"`` (objective (*) only).
        image_size: ``(width, height)``: clip the contour renders to the image, so the image
            border is not an edge (as for the annotator); None: no clipping.
        iters: LM iteration cap of each point-stage LM and of each contour round.
        contour_iters: contour (render + re-match) rounds.
        contour_starts: how many of the best distinct point-stage solutions of a frame are
            contour-refined (the lowest contour cost wins).
        smooth_iters: LM iteration cap of the joint point-stage solve.
        tol: relative cost decrease under which an LM stops.
        symmetric_init: also start from ``init_R @ S_g`` for the finite symmetry elements.
        n_restarts: extra local starts (the init rotated by ``restart_deg`` about +-x, +-y, +-z
            of the camera; at most 6).
        depth_restarts: the init translation scaled by these factors (a point on the same ray,
            at another depth -- the detector's depth is its least reliable output) as extra starts.
        n_global: rotations tried for frames with no usable init.
        min_clicks: frames with fewer valid clicks are left at the init (``converged=False``).
        point_spacing: see :func:`part_point_sets`.
        protocol: what the clicks are (:class:`hoi.objpose.protocol.ClickProtocol`): with ``keypoints`` (the
            paper's protocol) ``P_l`` is the part's annotation keypoints and there is no contour stage (``refine``
            is ignored); None or ``outline``: points on the parts' outlines, ``P_l`` from :func:`part_point_sets`.
        num_threads: torch intra-op threads during the solve (restored afterwards). The solve is
            many small tensor ops, for which one thread is fastest (measured: a nearest-point
            search 3.8 ms on 1 thread vs 57 ms on 2 threads of a busy 2-core machine); None
            leaves torch's setting alone.

    Returns:
        :class:`ObjectPoseFit` with a leading ``B`` on every field.

    Raises:
        ValueError: bad shapes or intrinsics, out-of-range part labels, non-positive scale, or a
        frame with fewer than ``min_clicks`` clicks and no usable init.
    """
    if refine not in ("contour", "none"):
        raise ValueError(f"refine must be 'contour' or 'none', got {refine!r}")
    if protocol is not None:
        protocol = protocol.for_template(template)
    settings = PoseSolveSettings(
        smooth_weight=smooth_weight,
        robust=robust,
        sigma_px=sigma_px,
        refine=protocol.refine if protocol is not None else refine,
        image_size=image_size,
        iters=iters,
        contour_iters=contour_iters,
        contour_starts=contour_starts,
        smooth_iters=smooth_iters,
        tol=tol,
        symmetric_init=symmetric_init,
        n_restarts=n_restarts,
        restart_deg=restart_deg,
        depth_restarts=depth_restarts,
        n_global=n_global,
        min_clicks=min_clicks,
        point_spacing=point_spacing,
        protocol=protocol,
    )
    prev_threads = torch.get_num_threads()
    if num_threads is not None:
        torch.set_num_threads(int(num_threads))
    try:
        # no autograd anywhere in the solver (its Jacobians are written out): inference mode skips torch's
        # autograd dispatch on each of its many small operations (about 10% of its CPU, the same values)
        with torch.inference_mode():
            return _solve(clicks, template, K, init_R, init_t, scale, settings)
    finally:
        torch.set_num_threads(prev_threads)


def _solve(clicks, template, K, init_R, init_t, scale, cfg: PoseSolveSettings) -> ObjectPoseFit:
    """:func:`solve_object_poses` with its options in ``cfg`` (the torch threads already set)."""
    # 1. the problem, the clicks and the inits of the B frames
    prob = _Problem(template, cfg.point_spacing, cfg.protocol)
    fr = _prepare_frames(prob, clicks, K, init_R, init_t, scale, cfg.min_clicks)
    # 2. start candidates of the frames with enough clicks
    cand_frame, cand_R, cand_t = _start_candidates(prob, fr, cfg)
    R_out = np.where(fr.usable[:, None, None], fr.R0, np.eye(3))
    t_out = fr.t_start.copy()
    iters_out = np.zeros(fr.B, dtype=np.int64)
    conv_out = np.zeros(fr.B, dtype=bool)
    if cand_frame:
        # 3. point stage (objective (*)): all starts of all frames at once
        sol, raw = _point_stage(prob, fr, cand_frame, cand_R, cand_t, cfg)
        # 4. contour stage on the best few distinct point-stage solutions of every frame, and the raw inits
        if cfg.refine == "contour":
            sol = _contour_stage(prob, sol, raw, cfg)
        # 5. the best solution of every frame
        _select_best(fr, sol, cfg.smooth_weight, R_out, t_out, iters_out, conv_out)
        # 6. joint refinement of the frames with the temporal term
        if cfg.smooth_weight > 0 and fr.frame_ok.sum() >= 2:
            _joint_refine(prob, fr, cfg, R_out, t_out, iters_out, conv_out)
    # frames left alone keep their init exactly
    R_out[~fr.frame_ok] = fr.R0[~fr.frame_ok]
    t_out[~fr.frame_ok] = fr.t0[~fr.frame_ok]
    # 7. residuals at the solution and at the init
    return _fit_result(prob, fr, R_out, t_out, iters_out, conv_out)


@dataclass
class _Batch:
    """The ``B`` frames of one solve: clicks (``M`` per frame) and inits.

    Attributes:
        B: the number of frames.
        D_all: the clicks of every frame (:class:`_Data`, one row per frame).
        valid: ``(B, M)`` bool tensor, the valid clicks.
        s_np: ``(B,)`` relative object scales.
        R0, t0: ``(B, 3, 3)``, ``(B, 3)`` the inits as given (NaN when None).
        have_R: ``(B,)`` bool, a finite rotation init with ``det = 1``.
        usable: ``(B,)`` bool, a usable init (rotation and translation with ``t_z > 0``).
        n_valid: ``(B,)`` valid clicks per frame.
        frame_ok: ``(B,)`` bool, at least ``min_clicks`` valid clicks (solved).
        t_start: ``(B, 3)`` the init translation, or the guess from the clicks where there is none.
    """

    B: int
    D_all: _Data
    valid: torch.Tensor
    s_np: np.ndarray
    R0: np.ndarray
    t0: np.ndarray
    have_R: np.ndarray
    usable: np.ndarray
    n_valid: np.ndarray
    frame_ok: np.ndarray
    t_start: np.ndarray


def _prepare_frames(prob: _Problem, clicks, K, init_R, init_t, scale, min_clicks) -> _Batch:
    """Check and convert the inputs of :func:`solve_object_poses` (``clicks (B, M, 3)``, ``K (4,)|(B, 4)``,
    ``init_R (B, 3, 3)|None``, ``init_t (B, 3)|None``, ``scale (B,)|float``).

    Raises:
        ValueError: see :func:`solve_object_poses`.
    """
    clicks = np.asarray(clicks, dtype=np.float64)
    if clicks.ndim != 3 or clicks.shape[-1] != 3:
        raise ValueError(f"clicks must have shape (B, M, 3), got {clicks.shape}")
    B = clicks.shape[0]
    uv, lab, valid = _clicks_tensor(clicks, prob.n_parts)
    Kt = _intrinsics(K, B)
    s_np = np.broadcast_to(np.asarray(scale, dtype=np.float64), (B,)).copy()
    if not (np.isfinite(s_np).all() and (s_np > 0).all()):
        raise ValueError("scale must be finite and positive")
    st = torch.as_tensor(s_np, dtype=_DT)
    D_all = _Data(st, Kt, uv, lab, valid)

    R0 = np.full((B, 3, 3), np.nan) if init_R is None else np.array(init_R, dtype=np.float64).reshape(B, 3, 3)
    t0 = np.full((B, 3), np.nan) if init_t is None else np.array(init_t, dtype=np.float64).reshape(B, 3)
    have_R = np.isfinite(R0).all((-1, -2))
    have_R &= np.abs(np.linalg.det(np.where(have_R[:, None, None], R0, np.eye(3))) - 1.0) < 1e-3
    have_t = np.isfinite(t0).all(-1) & (np.nan_to_num(t0[:, 2], nan=-1.0) > 0)
    usable = have_R & have_t
    n_valid = valid.sum(-1).numpy()
    frame_ok = n_valid >= int(min_clicks)
    bad = ~frame_ok & ~usable
    if bad.any():
        raise ValueError(
            f"frames {np.flatnonzero(bad).tolist()} have fewer than {min_clicks} valid clicks and no usable init"
        )
    t_start = np.where(have_t[:, None], t0, _t_from_clicks(uv.numpy(), valid.numpy(), Kt.numpy(), s_np, prob.size))
    return _Batch(B, D_all, valid, s_np, R0, t0, have_R, usable, n_valid, frame_ok, t_start)


def _start_candidates(prob: _Problem, fr: _Batch, cfg: PoseSolveSettings) -> tuple[list, list, list]:
    """The start poses of the solved frames (module docstring, "Starts"), in frame order.

    Returns:
        ``(frame, R, t)``: ``N`` frame indices, ``N`` rotations ``(3, 3)`` and ``N`` translations ``(3,)``.
    """
    local = [np.eye(3)]
    if cfg.n_restarts > 0:
        from scipy.spatial.transform import Rotation

        axes = np.concatenate([np.eye(3), -np.eye(3)])[[0, 3, 1, 4, 2, 5]][: min(int(cfg.n_restarts), 6)]
        local += list(Rotation.from_rotvec(axes * np.radians(cfg.restart_deg)).as_matrix())
    sym = prob.sym_rotations if (cfg.symmetric_init and not prob.spherical) else np.eye(3)[None]
    glob = _fibonacci_rotations(int(cfg.n_global)) if cfg.n_global > 0 else np.eye(3)[None]
    cand_frame, cand_R, cand_t = [], [], []
    dfac = [float(f) for f in cfg.depth_restarts]
    R0, t_start = fr.R0, fr.t_start
    for b in np.flatnonzero(fr.frame_ok):
        if prob.spherical:
            Rs = [R0[b] if fr.have_R[b] else np.eye(3)]
            ts = [t_start[b]] + [t_start[b] * f for f in dfac]
            Rs = Rs * len(ts)
        elif fr.have_R[b]:
            # the init and its symmetric twins; local rotation restarts; depth restarts along the ray
            Rs = [L @ R0[b] @ S for S in sym for L in local]
            ts = [t_start[b]] * len(Rs)
            for S in sym:
                Rs += [R0[b] @ S] * len(dfac)
                ts += [t_start[b] * f for f in dfac]
        else:  # no usable init: rotations over SO(3), depth from the clicks' spread
            Rs = list(glob)
            ts = [t_start[b]] * len(Rs)
        cand_frame += [b] * len(Rs)
        cand_R += Rs
        cand_t += ts
    return cand_frame, cand_R, cand_t


@dataclass
class _Solutions:
    """``N`` candidate solutions of the frames of one solve.

    Attributes:
        frame: ``(N,)`` the frame of each (numpy).
        D: their clicks (:class:`_Data`, one row per candidate; not updated by the contour stage).
        R, t: ``(N, 3, 3)``, ``(N, 3)`` tensors.
        cost: ``(N,)`` the last stage's cost; its: ``(N,)`` LM iterations; conv: ``(N,)`` bool converged.
    """

    frame: np.ndarray
    D: _Data
    R: torch.Tensor
    t: torch.Tensor
    cost: torch.Tensor
    its: torch.Tensor
    conv: torch.Tensor


def _point_stage(
    prob: _Problem, fr: _Batch, cand_frame: list, cand_R: list, cand_t: list, cfg: PoseSolveSettings
) -> tuple[_Solutions, tuple[np.ndarray, torch.Tensor, torch.Tensor]]:
    """LM on objective (*) from every start: plain squares, then (``robust``) the graduated Geman-McClure
    (``sigma`` 4x, 2x, 1x) from the L2 solutions and from the raw starts (outlier clicks can drag the L2
    solution out of the right basin).

    Returns:
        the solutions (``N`` starts, ``2 N`` when robust), and the raw inits ``(rows (F,), R (F, 3, 3),
        t (F, 3))``: the first start of each frame with a usable init, as given.
    """
    cf = torch.as_tensor(np.asarray(cand_frame))
    Dc = fr.D_all.take(cf)
    Rc = torch.as_tensor(np.asarray(cand_R), dtype=_DT)
    tc = torch.as_tensor(np.asarray(cand_t), dtype=_DT)
    raw = np.flatnonzero(fr.usable[np.asarray(cand_frame)] & (np.r_[-1, cand_frame[:-1]] != np.asarray(cand_frame)))
    R_raw, t_raw = Rc[raw], tc[raw]  # the detector's init of each frame, as given
    R_start, t_start_c = Rc, tc
    Rc, tc, cost, its, conv = _lm_independent(prob, Rc, tc, Dc, float("inf"), cfg.iters, cfg.tol)
    if cfg.robust:
        cf = torch.cat([cf, cf])
        Dc = fr.D_all.take(cf)
        Rc, tc = torch.cat([Rc, R_start]), torch.cat([tc, t_start_c])
        its = torch.cat([its, torch.zeros_like(its)])
        for f in (16.0, 4.0, 1.0):
            Rc, tc, cost, its2, conv = _lm_independent(prob, Rc, tc, Dc, cfg.sigma2 * f, cfg.iters, cfg.tol)
            its = its + its2
    return _Solutions(cf.numpy(), Dc, Rc, tc, cost, its, conv), (raw, R_raw, t_raw)


def _contour_stage(
    prob: _Problem, sol: _Solutions, raw: tuple[np.ndarray, torch.Tensor, torch.Tensor], cfg: PoseSolveSettings
) -> _Solutions:
    """Contour-refine the ``contour_starts`` best distinct point-stage solutions of every frame and the raw
    inits ``raw = (rows (F,), R (F, 3, 3), t (F, 3))`` (the point stage can be led astray by outlier clicks
    that interior points explain; the outline objective is not). Iterations add to the point stage's."""
    raw_rows, R_raw, t_raw = raw
    keep = _distinct_best(sol.frame, sol.cost.numpy(), sol.R.numpy(), sol.t.numpy(), int(cfg.contour_starts))
    kt = torch.as_tensor(keep)
    rt = torch.as_tensor(raw_rows)
    Rk, tk = torch.cat([sol.R[kt], R_raw]), torch.cat([sol.t[kt], t_raw])
    rows = torch.cat([kt, rt])
    Rc, tc, cost, cits, cconv = _contour_refine(
        prob,
        Rk,
        tk,
        sol.D.take(rows),
        torch.ones(len(rows), dtype=torch.bool),
        cfg.sigma2,
        0.0,
        cfg.contour_iters,
        cfg.iters,
        cfg.tol,
        cfg.image_size,
    )
    its = torch.cat([sol.its[kt], torch.zeros(len(raw_rows), dtype=sol.its.dtype)]) + cits
    conv = torch.cat([sol.conv[kt], torch.ones(len(raw_rows), dtype=torch.bool)]) & cconv
    return _Solutions(sol.frame[rows.numpy()], sol.D, Rc, tc, cost, its, conv)


def _select_best(
    fr: _Batch,
    sol: _Solutions,
    smooth_weight: float,
    R_out: np.ndarray,
    t_out: np.ndarray,
    iters_out: np.ndarray,
    conv_out: np.ndarray,
) -> None:
    """Write the lowest-cost solution of every solved frame into ``R_out (B, 3, 3)``, ``t_out (B, 3)``,
    ``iters_out (B,)``, ``conv_out (B,)``; with ``smooth_weight > 0``, among (near-)equivalent solutions the
    one closest to the previous frame's choice."""
    cost_np, Rc_np, tc_np = sol.cost.numpy(), sol.R.numpy(), sol.t.numpy()
    for b in np.flatnonzero(fr.frame_ok):
        ids = np.flatnonzero(sol.frame == b)
        best = ids[np.argmin(cost_np[ids])]
        if smooth_weight > 0 and b > 0 and fr.frame_ok[b - 1]:
            eq = ids[cost_np[ids] <= cost_np[best] * 1.02 + 1e-6 * max(1, fr.n_valid[b])]
            rel = np.einsum("nji,jk->nik", Rc_np[eq], R_out[b - 1])
            best = eq[np.argmax(np.trace(rel, axis1=1, axis2=2))]
        R_out[b], t_out[b] = Rc_np[best], tc_np[best]
        iters_out[b], conv_out[b] = int(sol.its[best]), bool(sol.conv[best])


def _joint_refine(
    prob: _Problem,
    fr: _Batch,
    cfg: PoseSolveSettings,
    R_out: np.ndarray,
    t_out: np.ndarray,
    iters_out: np.ndarray,
    conv_out: np.ndarray,
) -> None:
    """Refine the solved frames of ``R_out (B, 3, 3)``, ``t_out (B, 3)`` jointly with the temporal term (contour
    rounds or, with ``refine="none"``, the point-stage LM), in place; iterations add to ``iters_out (B,)``."""
    frame_ok = fr.frame_ok
    fo = torch.as_tensor(frame_ok)
    R_t, t_t = torch.as_tensor(R_out, dtype=_DT), torch.as_tensor(t_out, dtype=_DT)
    c2 = _smooth_setup(prob, t_t, fr.D_all, fo, cfg.smooth_weight)
    if cfg.refine == "contour":
        R_t, t_t, _c, jits, jconv = _contour_refine(
            prob, R_t, t_t, fr.D_all, fo, cfg.sigma2, c2, cfg.contour_iters, cfg.smooth_iters, cfg.tol, cfg.image_size
        )
        jits, jconv = jits.numpy()[frame_ok], jconv.numpy()[frame_ok]
    else:
        R_t, t_t, _c, jits, jconv = _lm_joint(prob, R_t, t_t, fr.D_all, fo, cfg.sigma2, c2, cfg.smooth_iters, cfg.tol)
    iters_out[frame_ok] += jits
    conv_out[frame_ok] &= jconv
    R_out[frame_ok] = R_t.numpy()[frame_ok]
    t_out[frame_ok] = t_t.numpy()[frame_ok]


def _fit_result(
    prob: _Problem, fr: _Batch, R_out: np.ndarray, t_out: np.ndarray, iters_out: np.ndarray, conv_out: np.ndarray
) -> ObjectPoseFit:
    """The :class:`ObjectPoseFit` of the poses ``R_out (B, 3, 3)``, ``t_out (B, 3)``, with the RMS of objective
    (*) at them and at the usable inits (NaN elsewhere)."""

    def rms(Rx, tx):
        d2, _ = _match_points(prob, torch.as_tensor(Rx, dtype=_DT), torch.as_tensor(tx, dtype=_DT), fr.D_all)
        n = fr.valid.sum(-1)
        return torch.where(
            n > 0, (d2.sum(-1) / n.clamp_min(1)).sqrt(), torch.full((fr.B,), float("nan"), dtype=_DT)
        ).numpy()

    res = rms(R_out, t_out)
    R_init = np.where(fr.usable[:, None, None], fr.R0, np.eye(3))
    res_init = np.where(fr.usable, rms(R_init, np.where(fr.usable[:, None], fr.t0, fr.t_start)), np.nan)
    return ObjectPoseFit(
        R=R_out,
        t=t_out,
        residual_px=res,
        residual_px_init=res_init,
        n_clicks=fr.n_valid.astype(np.int64),
        converged=conv_out & fr.frame_ok,
        iterations=iters_out,
    )


def solve_object_pose(clicks, template, K, init_R=None, init_t=None, scale=1.0, **kwargs) -> ObjectPoseFit:
    """One frame: ``clicks (M, 3)``, ``K (4,)``, ``init_R (3, 3)``, ``init_t (3,)``, scalar ``scale``.

    Options as :func:`solve_object_poses` (``smooth_weight`` is ignored). Returns an
    :class:`ObjectPoseFit` with unbatched fields. With fewer than ``min_clicks`` valid clicks the
    init is returned with ``converged=False`` (``ValueError`` if there is no usable init either).
    """
    clicks = np.asarray(clicks, dtype=np.float64)
    if clicks.ndim != 2 or clicks.shape[-1] != 3:
        raise ValueError(f"clicks must have shape (M, 3), got {clicks.shape}")
    kwargs.pop("smooth_weight", None)
    if hasattr(K, "fx"):
        K = [K.fx, K.fy, K.cx, K.cy]
    fit = solve_object_poses(
        clicks[None],
        template,
        np.asarray(K, dtype=np.float64).reshape(4),
        None if init_R is None else np.asarray(init_R, dtype=np.float64)[None],
        None if init_t is None else np.asarray(init_t, dtype=np.float64)[None],
        np.asarray(scale, dtype=np.float64).reshape(1),
        **kwargs,
    )
    return ObjectPoseFit(
        R=fit.R[0],
        t=fit.t[0],
        residual_px=float(fit.residual_px[0]),
        residual_px_init=float(fit.residual_px_init[0]),
        n_clicks=int(fit.n_clicks[0]),
        converged=bool(fit.converged[0]),
        iterations=int(fit.iterations[0]),
    )
