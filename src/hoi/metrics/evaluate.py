"""Per-frame and per-table errors of human-object reconstructions against the ground truth.

Everything is in the body frame of docs/conventions.md (pelvis at the origin, zero global orientation); the object is
``X = s * V @ R.T + t`` for template vertices ``V``. Per frame (:func:`frame_errors`):

- ``wildhoi_smpl_cm``, ``wildhoi_object_cm``: chamfer distance (cm) between 10,000 surface samples of the
  predicted and the true mesh, no alignment (the paper's WildHOI protocol);
- ``behave_smpl_cm``, ``behave_object_cm``: the same after one similarity Procrustes fitted on the concatenated
  ``[body; object]`` vertices (prediction onto truth) and applied to the prediction (the BEHAVE protocol);
- ``rotation_deg``: object rotation error, minimised over the category's symmetries;
- ``translation_cm``: ``|t_pred - t_true|`` (cm), the object's translation relative to the body.

Both protocols share the same surface samples: a similarity maps a uniform surface sampling to a uniform
sampling of the transformed surface, so the BEHAVE samples of the prediction are the transformed WildHOI ones.
The two protocols then differ only by the alignment, and each frame costs half the sampling.

Known limitation: the BEHAVE Procrustes uses vertex correspondence, so a prediction in a symmetric twin pose of
the truth (same surface, permuted vertices) is aligned with the wrong object correspondences; the body, with
many more vertices, dominates that fit.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from hoi.objects.symmetry import Symmetry, rotation_error_deg
from hoi.seeding import rng as make_rng
from hoi.tables.joints import NUM_BODY_POSE

from . import _checks
from .procrustes import apply_similarity, similarity_procrustes
from .surface import chamfer_distance, sample_surface

__all__ = ["FIT_COLUMNS", "METRIC_KEYS", "TRUTH_COLUMNS", "evaluate_fit", "frame_errors", "object_vertices"]

#: The six per-frame errors, in report order.
METRIC_KEYS: tuple[str, ...] = (
    "wildhoi_smpl_cm",
    "wildhoi_object_cm",
    "behave_smpl_cm",
    "behave_object_cm",
    "rotation_deg",
    "translation_cm",
)
_PARAMS = ("betas", "body_pose", "obj_R", "obj_t", "obj_scale", "obj_articulation")
#: Columns :func:`evaluate_fit` needs in the ground-truth table.
TRUTH_COLUMNS: tuple[str, ...] = ("video", "frame_id", *_PARAMS)
#: Columns :func:`evaluate_fit` needs in the fit table (final and initial estimates).
FIT_COLUMNS: tuple[str, ...] = (*TRUTH_COLUMNS, *(f"init_{p}" for p in _PARAMS))

_CM = 100.0


def frame_errors(
    pred_body: np.ndarray,
    true_body: np.ndarray,
    body_faces: np.ndarray,
    pred_obj: np.ndarray,
    true_obj: np.ndarray,
    obj_faces: np.ndarray,
    pred_R: np.ndarray,
    true_R: np.ndarray,
    pred_t: np.ndarray,
    true_t: np.ndarray,
    symmetry: Symmetry | None,
    rng: np.random.Generator,
    n_samples: int = 10000,
) -> dict[str, float]:
    """The six errors of one frame (see the module docstring), inputs in metres, body frame.

    Args:
        pred_body: ``(Vb, 3)`` predicted body vertices.
        true_body: ``(Vb, 3)`` true body vertices.
        body_faces: ``(Fb, 3)`` body triangles.
        pred_obj: ``(Vo, 3)`` predicted object vertices.
        true_obj: ``(Vo, 3)`` true object vertices.
        obj_faces: ``(Fo, 3)`` object triangles.
        pred_R: ``(3, 3)`` predicted object rotation (body frame).
        true_R: ``(3, 3)`` true object rotation.
        pred_t: ``(3,)`` predicted object translation (metres).
        true_t: ``(3,)`` true object translation.
        symmetry: the category's :class:`~hoi.objects.symmetry.Symmetry` (``None``: no symmetry).
        rng: random generator for the surface samples (drawn in the order true body, true object, predicted
            body, predicted object; ``4 * 3 * n_samples`` uniforms).
        n_samples: surface samples per mesh.
        estimates: which estimates to score, ``"final"`` and/or ``"init"`` (the initial estimate is the same for
            every method of a category, so the DAG scores it once).

    Returns:
        ``{key: float}`` for the keys of :data:`METRIC_KEYS` (cm and degrees).
    """
    true_body = _checks.points(true_body, "true_body")
    pred_body = _checks.points(pred_body, "pred_body", n=len(true_body))
    body_faces = _checks.faces(body_faces, "body_faces", len(true_body))
    true_obj = _checks.points(true_obj, "true_obj")
    pred_obj = _checks.points(pred_obj, "pred_obj", n=len(true_obj))
    obj_faces = _checks.faces(obj_faces, "obj_faces", len(true_obj))
    pred_R = _checks.array(pred_R, "pred_R", (3, 3))
    true_R = _checks.array(true_R, "true_R", (3, 3))
    pred_t = _checks.array(pred_t, "pred_t", (3,))
    true_t = _checks.array(true_t, "true_t", (3,))
    if symmetry is not None and not isinstance(symmetry, Symmetry):
        raise ValueError(f"symmetry must be a hoi.objects.Symmetry or None, got {type(symmetry).__name__}")

    tb = sample_surface(true_body, body_faces, n_samples, rng)
    to = sample_surface(true_obj, obj_faces, n_samples, rng)
    pb = sample_surface(pred_body, body_faces, n_samples, rng)
    po = sample_surface(pred_obj, obj_faces, n_samples, rng)
    s, R, t = similarity_procrustes(np.concatenate([pred_body, pred_obj]), np.concatenate([true_body, true_obj]))
    return {
        "wildhoi_smpl_cm": _CM * chamfer_distance(pb, tb),
        "wildhoi_object_cm": _CM * chamfer_distance(po, to),
        "behave_smpl_cm": _CM * chamfer_distance(apply_similarity(pb, s, R, t), tb),
        "behave_object_cm": _CM * chamfer_distance(apply_similarity(po, s, R, t), to),
        "rotation_deg": float(rotation_error_deg(pred_R, true_R, symmetry)),
        "translation_cm": _CM * float(np.linalg.norm(pred_t - true_t)),
    }


def object_vertices(template, R: np.ndarray, t: np.ndarray, scale: float, articulation: np.ndarray) -> np.ndarray:
    """Object vertices in the body frame, ``s * V(articulation) @ R.T + t``.

    Args:
        template: the category's :class:`~hoi.objects.ObjectTemplate`.
        R: ``(3, 3)`` rotation; t: ``(3,)`` translation (metres); scale: relative scale ``s``.
        articulation: ``(A,)`` joint angles in ``sorted(template.articulation)`` order (radians); a single
            ``0.0`` (or all zeros) for a category without articulation.

    Returns:
        ``(Vo, 3)`` float64 vertices.
    """
    R = _checks.array(R, "R", (3, 3))
    t = _checks.array(t, "t", (3,))
    scale = _checks.scalar(scale, "scale")
    art = np.asarray(articulation, dtype=np.float64).reshape(-1)
    if not np.isfinite(art).all():
        raise ValueError("articulation holds NaN or infinite values")
    names = sorted(template.articulation)
    if names:
        if len(art) != len(names):
            raise ValueError(
                f"articulation must have {len(names)} values ({names}) for {template.name}, got {len(art)}"
            )
        V = template.vertices_at(**dict(zip(names, art.tolist())))
    else:
        if np.any(art != 0.0):
            raise ValueError(f"articulation: {template.name} has no articulation, got non-zero values {art}")
        V = np.asarray(template.vertices, dtype=np.float64)
    return scale * V @ R.T + t


def evaluate_fit(
    fit: pd.DataFrame,
    truth: pd.DataFrame,
    body_model,
    template,
    seed: int = 0,
    n_samples: int = 10000,
    estimates: tuple[str, ...] = ("final", "init"),
) -> tuple[pd.DataFrame, dict]:
    """Errors of every fitted frame (final and initial estimate) against the ground truth.

    Args:
        fit: one row per test frame with the columns of :data:`FIT_COLUMNS`: ``video`` str, ``frame_id`` int,
            ``betas (nb,)``, ``body_pose (21, 3)``, ``obj_R (3, 3)``, ``obj_t (3,)``, ``obj_scale`` float,
            ``obj_articulation (A,)`` and the same with the prefix ``init_`` (array cells may be nested
            lists / object arrays, as read from Parquet).
        truth: the truth table (:mod:`hoi.tables.truth`) with :data:`TRUTH_COLUMNS`; may hold
            more frames than ``fit``.
        body_model: a :class:`hoi.body.BodyModel`, or any callable ``body_model(betas (B, nb), body_pose
            (B, 21, 3)) -> output`` with ``output.vertices (B, Vb, 3)`` torch tensors in the body frame, and a
            ``faces (Fb, 3)`` attribute (tensor or array); ``dtype``/``device`` attributes are used if present.
        template: the category's :class:`~hoi.objects.ObjectTemplate`.
        seed: the metrics seed; each frame's samples come from ``hoi.seeding.rng(seed, "metrics", video,
            frame_id)``, the same stream for the final and the initial estimate.
        n_samples: surface samples per mesh.
        estimates: which estimates to score, ``"final"`` and/or ``"init"`` (the initial estimate is the same for
            every method of a category, so the DAG scores it once).

    Returns:
        ``(rows, summary)``: ``rows`` a DataFrame with ``video, frame_id``, the :data:`METRIC_KEYS` and the same
        with the prefix ``init_``, in the order of ``fit``; ``summary = {"frames": n, "metrics": {key: mean},
        "init_metrics": {key: mean}}`` (an estimate not scored has ``None`` and no columns).

    Raises:
        ValueError: empty ``fit``, missing columns, duplicate frames, a fit frame without a truth row (named),
            malformed arrays.
    """
    unknown = set(estimates) - {"final", "init"}
    if unknown or not estimates:
        raise ValueError(f"estimates must name 'final' and/or 'init', got {estimates!r}")
    prefixes = tuple(p for e, p in (("final", ""), ("init", "init_")) if e in estimates)
    _require_columns(fit, ("video", "frame_id", *(f"{p}{c}" for p in prefixes for c in _PARAMS)), "fit")
    _require_columns(truth, TRUTH_COLUMNS, "truth")
    if len(fit) == 0:
        raise ValueError("fit is empty: no frames to evaluate")
    keys = _frame_keys(fit, "fit")
    truth_keys = _frame_keys(truth, "truth")
    index = {k: i for i, k in enumerate(truth_keys)}
    missing = [k for k in keys if k not in index]
    if missing:
        shown = ", ".join(f"{v}/{f}" for v, f in missing[:5])
        raise ValueError(
            f"truth has no row for fit frame(s) {shown}" + (f" (+{len(missing) - 5} more)" if len(missing) > 5 else "")
        )
    truth = truth.iloc[[index[k] for k in keys]].reset_index(drop=True)
    fit = fit.reset_index(drop=True)

    body_faces = _to_numpy(body_model.faces).astype(np.int64)
    params = {**{p: _params(fit, p, "fit") for p in prefixes}, "true": _params(truth, "", "truth")}
    bodies = {k: _body_vertices(body_model, p["betas"], p["body_pose"]) for k, p in params.items()}

    rows = []
    for i, (video, frame_id) in enumerate(keys):
        where = f"{video}/{frame_id}"
        try:
            objs = {
                k: object_vertices(template, p["obj_R"][i], p["obj_t"][i], p["obj_scale"][i], p["obj_articulation"][i])
                for k, p in params.items()
            }
        except ValueError as e:
            raise ValueError(f"frame {where}: {e}") from None
        row = {"video": video, "frame_id": frame_id}
        true = params["true"]
        for prefix in prefixes:
            p = params[prefix]
            errs = frame_errors(
                bodies[prefix][i],
                bodies["true"][i],
                body_faces,
                objs[prefix],
                objs["true"],
                template.faces,
                p["obj_R"][i],
                true["obj_R"][i],
                p["obj_t"][i],
                true["obj_t"][i],
                template.symmetry,
                make_rng(seed, "metrics", video, frame_id),
                n_samples,
            )
            row.update({prefix + k: v for k, v in errs.items()})
        rows.append(row)
    table = pd.DataFrame(rows, columns=["video", "frame_id", *(p + k for p in prefixes for k in METRIC_KEYS)])
    means = {p: {k: float(table[p + k].mean()) for k in METRIC_KEYS} if p in prefixes else None for p in ("", "init_")}
    summary = {"frames": len(table), "metrics": means[""], "init_metrics": means["init_"]}
    return table, summary


# ----------------------------------------------------------------------------- helpers
def _require_columns(df, columns, name: str) -> None:
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{name} must be a pandas DataFrame, got {type(df).__name__}")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{name} is missing columns {missing}")


def _frame_keys(df: pd.DataFrame, name: str) -> list[tuple[str, int]]:
    keys = [(str(v), int(f)) for v, f in zip(df["video"], df["frame_id"])]
    seen: set = set()
    for k in keys:
        if k in seen:
            raise ValueError(f"{name} has more than one row for frame {k[0]}/{k[1]}")
        seen.add(k)
    return keys


def _nested(x) -> np.ndarray:
    """Nested lists / object arrays (Parquet list cells) -> a float64 array."""
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.dtype == object):
        if len(x) == 0:
            return np.zeros(0)
        return np.stack([_nested(e) for e in x])
    return np.asarray(x, dtype=np.float64)


def _column(df: pd.DataFrame, column: str, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Column ``column`` of ``df`` as an ``(N, *shape)`` float64 array (``-1``: any one size)."""
    try:
        a = np.stack([_nested(x) for x in df[column]])
        a = a.reshape(len(df), *shape)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}.{column}: cells must be numeric arrays of shape {shape} ({e})") from None
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a.reshape(len(df), -1)).all(axis=1))[0]
        raise ValueError(
            f"{name}.{column} holds NaN or infinite values (frame {df['video'].iloc[bad]}/{df['frame_id'].iloc[bad]})"
        )
    return a


def _params(df: pd.DataFrame, prefix: str, name: str) -> Mapping[str, np.ndarray]:
    return {
        "betas": _column(df, prefix + "betas", (-1,), name),
        "body_pose": _column(df, prefix + "body_pose", (NUM_BODY_POSE, 3), name),
        "obj_R": _column(df, prefix + "obj_R", (3, 3), name),
        "obj_t": _column(df, prefix + "obj_t", (3,), name),
        "obj_scale": _column(df, prefix + "obj_scale", (), name),
        "obj_articulation": _column(df, prefix + "obj_articulation", (-1,), name),
    }


def _to_numpy(x) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def _body_vertices(body_model, betas: np.ndarray, body_pose: np.ndarray, batch: int = 32) -> np.ndarray:
    """``(N, Vb, 3)`` float64 body-frame vertices of ``betas (N, nb)``, ``body_pose (N, 21, 3)``."""
    import torch

    dtype = getattr(body_model, "dtype", torch.float32)
    device = getattr(body_model, "device", torch.device("cpu"))
    out = []
    with torch.no_grad():
        for i in range(0, len(betas), batch):
            b = torch.as_tensor(betas[i : i + batch], dtype=dtype, device=device)
            p = torch.as_tensor(body_pose[i : i + batch], dtype=dtype, device=device)
            out.append(_to_numpy(body_model(b, p).vertices).astype(np.float64))
    return np.concatenate(out)
