"""The prior diagnosis's reference rungs: diagnostics that read the test frames' truth, never methods.

Three measures per category (rule ``prior_references``, ``metrics/prior_diagnosis/{category}.references.json``):

- **the perfect density**: a fit whose ``L_prior`` is :class:`hoi.fit.reference_density.TrueLayoutDensity`, a
  Gaussian at each test frame's true layout at the default flow's training noise, through the fit's own prior
  path (the best any density at that noise could do);
- **the in-sample flow**: a flow with the default flow's architecture and training settings, trained on the test
  frames themselves: their true 2.5D items and ``virtual_views`` views of their true 3D layouts from the train
  annotations' cameras, conditioned on their own crops (the flow without its generalisation gap);
- **the default flow's landscape on its own train frames and on the test frames**, twice: in the flow's own
  convention, the annotated layout of each frame (the annotation stage's refit body and solved object, its assumed
  intrinsics) with the object slid along the annotated camera's ray; and at the frame's true layout, slid along
  the true camera's ray. Each gives the share of frames whose minimum lies within 10 cm of the layout. The
  annotated object's depth is the annotation's least reliable output (the clicks fix it only through the
  template's typical size) and the flow is never trained on it, only on its 2D projections, so the true-layout
  share is the one that says whether the flow learned where the object is. Reading the train frames' truth
  makes that row a diagnostic too.

Each fit is the method's own fit (``prior``: no contact; ``ours``: prior and contact; each at its own weights, as
``fit.methods`` merges them) with only the density changed.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping, Sequence

import numpy as np
import torch

from hoi.body import NUM_JOINTS
from hoi.fit.diagnosis import landscape_share, prior_landscape
from hoi.fit.optimize import FitSettings, condition_features, fit_frames
from hoi.fit.reference_density import TrueLayoutDensity
from hoi.fit.stage import load_fit_inputs
from hoi.flow import FlowConfig, FlowData, TrainConfig, item_dim, train_flow
from hoi.flow.model import flow_metadata, load_flow
from hoi.io import atomic_path, read_table
from hoi.items.views import true_items, virtual_views
from hoi.occlusion.mean import load_mean_occlusion
from hoi.settings.flow import split_settings
from hoi.tables import gather_rows, video_of_table
from hoi.tables import truth as truth_table
from hoi.tables.annotations import SCHEMA as ANNOTATION_SCHEMA
from hoi.tables.truth import true_layouts

log = logging.getLogger(__name__)


__all__ = ["annotated_layouts", "category_reference_rungs", "insample_flow", "landscape_share", "split_landscape"]


def annotated_layouts(
    annotation_paths: Sequence, video, frame_id, body, template
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The annotated layouts ``(B', 22 + K, 3)`` (body frame) and camera centres ``(B', 3)`` of the given frames
    that the annotation stage kept, with ``kept (B,)`` bool saying which (a frame its interaction filter rejected
    has no fitted layout): the refit body joints and the solved object's keypoints, ``C = -cam_R^T cam_T``."""
    cols = ("video", "frame_id", "kept", "betas", "body_pose", "cam_R", "cam_T", "obj_R", "obj_t", "obj_scale")
    rows: dict = {}
    for p in annotation_paths:
        ann, _ = read_table(p, ANNOTATION_SCHEMA, columns=list(cols))
        for j, (v, f) in enumerate(zip(ann["video"], ann["frame_id"])):
            rows[(str(v), int(f))] = {c: ann[c][j] for c in cols[2:]}
    try:
        sel = [rows[(str(v), int(f))] for v, f in zip(video, frame_id)]
    except KeyError as e:
        raise ValueError(f"frame {e.args[0]} is in no annotation table of {list(map(str, annotation_paths))}") from None
    kept = np.array([bool(r["kept"]) for r in sel], bool)
    sel = [r for r, k in zip(sel, kept) if k]
    if not sel:
        return np.zeros((0, 0, 3)), np.zeros((0, 3)), kept
    st = lambda k: np.stack([np.asarray(r[k], np.float64) for r in sel])  # noqa: E731
    with torch.no_grad():
        out = body(torch.as_tensor(st("betas"), dtype=body.dtype), torch.as_tensor(st("body_pose"), dtype=body.dtype))
    joints = out.joints.double().numpy()
    kp = np.asarray(template.keypoints, np.float64)
    obj = st("obj_scale")[:, None, None] * kp[None] @ np.swapaxes(st("obj_R"), 1, 2) + st("obj_t")[:, None]
    centres = -np.einsum("nji,nj->ni", st("cam_R"), st("cam_T"))
    return np.concatenate([joints, obj], 1), centres, kept


def insample_flow(
    flow_settings: dict,
    items: np.ndarray,
    layouts: np.ndarray,
    crops: np.ndarray | None,
    train_cameras: np.ndarray,
    seed: int = 0,
    num_threads: int | None = None,
    steps: int | None = None,
):
    """A flow trained on the frames it will be used on (a diagnostic: no generalisation gap).

    Args:
        flow_settings: the default flow's settings (``flow.defaults`` + ``per_category``); its architecture and
            training settings are kept, the supervision is replaced by ``virtual_views`` views of the true layouts.
        items: ``(B, n + 1, 3)`` the frames' true 2.5D items (the anchors); layouts: ``(B, n, 3)`` their true 3D
            keypoints; crops: ``(B, S, S, 3)`` uint8 their crops (``condition: image``) or None.
        train_cameras: ``(N, 3)`` camera centres to draw the virtual views from (the train annotations').
        steps: the number of optimisation steps (the default flow's own); None: the settings' epochs and cap.
    Returns:
        ``(flow, summary)``: the trained :class:`hoi.flow.HOIFlow` (last weights: there is no validation) and
        ``{"steps", "seconds", "train_nll_last"}``.
    """

    model_kw, train_kw = split_settings(flow_settings)
    condition = model_kw.get("condition", "image")
    if condition not in ("image", "none"):
        raise ValueError(f"the in-sample flow is built for the image or no condition, got {condition!r}")
    B = len(items)
    V = int(flow_settings.get("virtual_views", 16))
    rng = np.random.default_rng([int(seed), 7013])
    centres = np.asarray(train_cameras)[rng.integers(len(train_cameras), size=(B, V))]
    views = virtual_views(layouts, centres)
    data = FlowData(
        x=np.asarray(items, np.float32),
        crops=crops if condition == "image" else None,
        neighbours=np.arange(B * V).reshape(B, V),
        distances=np.zeros((B, V), np.float32),
        pool=views.reshape(B * V, *views.shape[2:]),
    )
    train_kw = {
        **train_kw,
        "patience": None,
        "select_best": False,
        "batch_size": min(train_kw.get("batch_size", 16), B),
    }
    if steps is not None:  # as many optimisation steps as the flow it stands in for, whatever the epoch size
        train_kw.update(max_steps=int(steps), epochs=int(steps))
    mc = FlowConfig(dim=item_dim(layouts.shape[1] - NUM_JOINTS), **model_kw)
    res = train_flow(data, None, mc, TrainConfig(seed=seed, **train_kw), num_threads=num_threads)
    return res.model, {"steps": res.steps, "seconds": res.seconds, "train_nll_last": res.history[-1]["train_nll"]}


def _translation_cm(res, t_true: np.ndarray) -> float:
    return float(100 * np.linalg.norm(res.obj_t - t_true, axis=-1).mean())


def category_reference_rungs(
    category: str,
    flow_path,
    flow_settings: dict,
    fit_settings: Mapping[str, dict],
    test: Mapping[str, object],
    train: Mapping[str, object],
    body,
    template,
    mean_path,
    out_json,
    offsets_cm=(-50, 50, 10),
    camera_steps: int = 30,
    camera_lr: float = 0.02,
    seed: int = 0,
    num_threads: int | None = None,
) -> dict:
    """The reference rungs of one category (see the module docstring); written to ``out_json`` and returned.

    Args:
        flow_path: the default flow; flow_settings: its settings.
        fit_settings: ``{method: its merged fit settings}`` of the methods fitted with each reference density,
            e.g. ``prior`` (no contact: the density alone) and ``ours`` (prior and contact), each with its own
            weights; the landscape takes ``virtual_cameras`` and ``prior_reduction`` from ``ours`` (else the first).
        test: ``{"annotations": [paths], "detections", "frames", "truth": {video: path}}`` of the test videos.
        train: ``{"annotations": [paths], "detections", "frames", "truth": {video: path}}`` of the train videos
            (the flow's own: its validation videos, read from its metadata, are left out of the train-frame
            landscape; without ``truth`` the train frames' true-layout landscape is left out).
        mean_path: the category's mean occlusion maps (the contact term of ``ours``).
    Returns:
        ``{"category", "perfect_density": {"sigma", "prior", "ours"}, "insample_flow": {"prior", "ours", ...},
        "landscape": {"train", "test", "train_truth", "test_truth"}, "frames", "weights": {method: {"lambda_prior",
        "lambda_contact"}}}``; fits are mean object
        translation errors (cm).
    """

    flow = _frozen(load_flow(flow_path))
    meta = flow_metadata(flow_path)
    crop = flow.config.image_size if flow.config.condition == "image" else None
    if not fit_settings:
        raise ValueError(f"{category}: the reference rungs need at least one method to fit")
    drop = ("flow", "max_correspondences")
    methods = {name: {k: v for k, v in s.items() if k not in drop} for name, s in fit_settings.items()}
    lead = fit_settings.get("ours") or next(iter(fit_settings.values()))
    n_corr = int(lead.get("max_correspondences", 300))
    inp = load_fit_inputs(category, test["annotations"], test["detections"], test["frames"], crop, n_corr, seed)
    L, _ = true_layouts(test["truth"], inp.video, inp.frame_id)
    t_true = np.asarray(gather_rows(test["truth"], truth_table.SCHEMA, inp.video, inp.frame_id, ["obj_t"])["obj_t"])
    mean = load_mean_occlusion(mean_path, category)

    def fits(density) -> dict:
        out = {}
        for name, s in methods.items():
            cfg = FitSettings.from_dict(s)
            res = fit_frames(
                inp, body, template, cfg, flow=density, mean_map=mean if cfg.uses_contact else None, seed=seed
            )
            out[name] = _translation_cm(res, t_true)
        return out

    # the train annotations' cameras (the virtual views' and the perfect density's distances)
    train_cams = _annotated_cameras(train["annotations"])
    sigma = float(flow_settings.get("noise", 0.04))
    record: dict = {
        "category": category,
        "frames": len(inp),
        "frames_skipped": len(inp.skipped),
        "weights": {name: {k: s[k] for k in ("lambda_prior", "lambda_contact")} for name, s in methods.items()},
    }
    dens = TrueLayoutDensity(L, sigma, float(np.median(np.linalg.norm(train_cams, axis=-1))))
    record["perfect_density"] = {"sigma": sigma, **fits(dens)}
    log.info("%s: perfect density %s", category, record["perfect_density"])

    items = true_items(test["truth"], inp.video, inp.frame_id)
    ins, summary = insample_flow(flow_settings, items, L, inp.crops, train_cams, seed, num_threads, meta.get("steps"))
    ins = _frozen(ins)
    record["insample_flow"] = {**summary, **fits(ins)}
    log.info("%s: in-sample flow %s", category, record["insample_flow"])

    lo, hi, step = offsets_cm
    offsets = np.arange(lo, hi + step / 2, step) / 100.0
    held = set(meta.get("validation_videos") or [])
    own = {**train, "annotations": [p for p in train["annotations"] if video_of_table(p) not in held]}
    landscape = lambda fl, fi, lay: split_landscape(  # noqa: E731
        fl, fi, *lay, offsets, lead, seed, camera_steps, camera_lr
    )
    truth = (L, items[:, -1], np.ones(len(L), bool))
    record["landscape"] = _default_flow_landscapes(
        category, flow, landscape, inp, test["annotations"], truth, own, crop, body, template, seed
    )
    # the in-sample flow's own frames and convention are the test frames' truth: how well this flow design fits
    # the depth of the frames it was trained on, when its views carry that depth
    record["insample_flow"]["landscape"] = landscape(ins, inp, truth)
    log.info("%s: default flow's landscape %s", category, record["landscape"])
    with atomic_path(out_json) as tmp:
        with open(tmp, "w") as f:
            json.dump(record, f, indent=1)
    return record


def _default_flow_landscapes(
    category, flow, landscape, inp, test_annotations, truth, train, crop, body, template, seed
) -> dict:
    """The default flow's landscapes: ``{"train", "test"}`` at the annotated layouts (the flow's convention) and
    ``{"train_truth", "test_truth"}`` at the true layouts from the true cameras (where the object is, not where the
    annotation put it: the flow never sees the annotated depth, only its 2D projections), on the annotation's kept
    train frames; ``train_truth`` only where ``train`` has truth tables.

    Args:
        landscape: ``(flow, inputs, (layouts, centres, kept)) -> split_landscape record``; inp: the test frames'
            fit inputs; truth: their ``(layouts, centres, kept)``; train: the flow's own train videos'
            ``{"annotations", "detections", "frames", "truth"}``.
    """

    train_inp = load_fit_inputs(category, train["annotations"], train["detections"], train["frames"], crop, 4, seed)
    annotated = lambda fi, paths: annotated_layouts(paths, fi.video, fi.frame_id, body, template)  # noqa: E731
    train_layouts = annotated(train_inp, train["annotations"])
    out = {
        "train": landscape(flow, train_inp, train_layouts),
        "test": landscape(flow, inp, annotated(inp, test_annotations)),
        "test_truth": landscape(flow, inp, truth),
    }
    kept = train_layouts[2]
    if train.get("truth") and kept.any():
        Lt, Ct = true_layouts(train["truth"], np.asarray(train_inp.video)[kept], np.asarray(train_inp.frame_id)[kept])
        out["train_truth"] = landscape(flow, train_inp, (Lt, Ct, kept))
    return out


def split_landscape(
    flow,
    inputs,
    layouts: np.ndarray,
    centres: np.ndarray,
    kept: np.ndarray,
    offsets,
    fit_settings: Mapping,
    seed: int = 0,
    camera_steps: int = 30,
    camera_lr: float = 0.02,
) -> dict:
    """A flow's landscape on some frames, cameras fixed and optimised: ``{"fixed": landscape_share,
    "optimised": ...}``, or ``{"frames": 0, "why"}`` when no frame has a layout.

    Args:
        inputs: the frames' :class:`hoi.fit.stage.FitInputs` ``(B)`` (their crops condition the flow).
        layouts: ``(B', n, 3)`` and centres ``(B', 3)``: the layouts and camera centres (body frame) of the
            ``kept (B,)`` frames in the flow's own convention (:func:`annotated_layouts`, or the truth for a flow
            trained on true items); offsets: ``(O,)`` metres along the camera's ray.
        fit_settings: the fit's settings (``virtual_cameras``, ``prior_reduction``).
    """
    ok = np.asarray(kept, bool)
    if not ok.any():
        return {"frames": 0, "why": "no frame with an annotated layout (none kept)"}
    feats = condition_features(flow, inputs)
    feats = None if feats is None else feats[torch.as_tensor(ok)]
    m = int(fit_settings.get("virtual_cameras", 8))
    reduction = fit_settings.get("prior_reduction", "per_dim")
    out = {}
    for tag, n_steps in (("fixed", 0), ("optimised", camera_steps)):
        c = prior_landscape(
            flow,
            feats,
            torch.as_tensor(layouts),
            NUM_JOINTS,
            torch.as_tensor(centres),
            offsets,
            m,
            seed,
            reduction,
            n_steps,
            camera_lr,
        )
        out[tag] = landscape_share(c, offsets)
    return out


def _frozen(flow):
    """A flow in float64 eval mode with its parameters frozen (a fixed density for the fit)."""
    flow = flow.double().eval()
    for p in flow.parameters():
        p.requires_grad_(False)
    return flow


def _annotated_cameras(annotation_paths: Sequence) -> np.ndarray:
    """The kept train frames' annotated camera centres ``(N, 3)`` (the last row of their 2.5D items)."""
    cams = []
    for p in annotation_paths:
        ann, _ = read_table(p, ANNOTATION_SCHEMA, columns=["kept", "x25d"])
        kept = np.asarray(ann["kept"], bool)
        if kept.any():
            cams.append(np.stack([np.asarray(x, np.float64)[-1] for x, k in zip(ann["x25d"], kept) if k]))
    if not cams:
        raise ValueError(f"no kept train frame in {list(map(str, annotation_paths))}")
    return np.concatenate(cams)
