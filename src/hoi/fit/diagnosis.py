"""Direct measures of a learned prior on test frames with known truth (synthetic world): where the gain is lost.

Two measures per frame (the ``ablation_prior_diagnosis`` target):

- the NLL of the frame's *true* 2.5D item (the true 3D keypoints seen from the true camera) under the flow,
  conditioned on the frame's image; compared between a conditioned and an unconditioned flow it says how much the
  condition tells;
- the prior's *landscape along the ambiguous coordinate*: ``L_prior`` at the true layout with the object moved
  along the test camera's ray by ``delta`` (metres), scaled with its distance so that its image stays the same
  (the scale-depth valley that the image terms leave open, :mod:`hoi.fit.optimize`). A prior that is flat along
  that valley cannot fix the object's depth; one whose minimum sits at ``delta = 0`` can.

Where the train videos' truth is given, each flow's landscape is also measured on its *own train frames* (the
videos it held out left out) at their true layouts: whether that rung's flow learned where the object is on the
frames it was trained on, which tells a generalisation loss (test frames) from a learning one (train frames).

Frames follow docs/conventions.md: points in the body frame, camera centre ``C = -cam_R^T cam_T``.
"""

from __future__ import annotations

import numpy as np
import torch

from hoi.body import NUM_JOINTS
from hoi.fit import losses as L
from hoi.fit.optimize import condition_features, draw_virtual_cameras
from hoi.fit.stage import add_truth, load_fit_inputs
from hoi.flow.model import flow_metadata, load_flow
from hoi.geometry import points_to_25d
from hoi.io import atomic_path
from hoi.tables import video_of_table
from hoi.tables.truth import true_layouts

__all__ = [
    "along_ray",
    "category_prior_diagnosis",
    "landscape_figure",
    "landscape_share",
    "prior_landscape",
    "true_item_nll",
]


def along_ray(layouts: torch.Tensor, n_body: int, centres: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """Layouts with the object slid along the camera's ray through its centre, scaled about the camera centre.

    Args:
        layouts: ``(B, n, 3)`` body joints (the first ``n_body``) and object keypoints, body frame.
        centres: ``(B, 3)`` the cameras' centres in the body frame.
        offsets: ``(O,)`` metres along the ray (positive: away from the camera).
    Returns:
        ``(B, O, n, 3)``: the object keypoints ``C + (X - C)(1 + delta / |c_o - C|)`` (``c_o`` the mean of the
        object keypoints), the joints unchanged.
    """
    B, n, _ = layouts.shape
    obj = layouts[:, n_body:]
    dist = (obj.mean(1) - centres).norm(dim=-1)  # (B,)
    f = 1 + offsets[None, :] / dist[:, None]  # (B, O)
    moved = centres[:, None, None] + (obj[:, None] - centres[:, None, None]) * f[..., None, None]
    body = layouts[:, None, :n_body].expand(B, len(offsets), n_body, 3)
    return torch.cat([body, moved], 2)


def true_item_nll(flow, features: torch.Tensor | None, layouts: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """``-log p`` (nats, whole item) of each frame's true 2.5D item under the flow.

    Args:
        features: ``(B, C)`` condition features (``flow.encode``) or None (unconditioned flow).
        layouts: ``(B, n, 3)``; centres: ``(B, 3)`` the true camera centres (body frame).
    Returns:
        ``(B,)``.
    """
    items = points_to_25d(layouts, centres).reshape(len(layouts), -1)
    with torch.no_grad():
        if features is None:
            return -flow.log_prob(items)
        return -flow.log_prob(items[:, None], features=features)[:, 0]


def prior_landscape(
    flow,
    features: torch.Tensor | None,
    layouts: torch.Tensor,
    n_body: int,
    test_centres: torch.Tensor,
    offsets,
    virtual_cameras: int = 8,
    seed: int = 0,
    reduction: str = "per_dim",
    camera_steps: int = 0,
    lr: float = 0.02,
) -> np.ndarray:
    """``L_prior`` (unweighted, ``reduction`` as in :func:`hoi.fit.losses.prior_loss`) along the ambiguous ray.

    The ``m`` virtual cameras are drawn from the flow for each frame (as the fit draws them, same seed); with
    ``camera_steps > 0`` they are then optimised (Adam, ``lr``) at each offset, as the fit optimises them, so the
    curve is the profile of the prior over the cameras.

    Args:
        layouts: ``(B, n, 3)`` true layouts; test_centres: ``(B, 3)`` the test cameras' centres (body frame).
        offsets: ``(O,)`` metres.
    Returns:
        ``(B, O)`` float64.
    """
    off = torch.as_tensor(np.asarray(offsets), dtype=layouts.dtype)
    X = along_ray(layouts, n_body, test_centres, off)  # (B, O, n, 3)
    B, O = X.shape[:2]
    cams0 = draw_virtual_cameras(flow, features, B, virtual_cameras, seed).to(layouts.dtype)
    cams = cams0[:, None].expand(B, O, virtual_cameras, 3).reshape(B * O, virtual_cameras, 3).clone()
    feats = None if features is None else features[:, None].expand(B, O, features.shape[-1]).reshape(B * O, -1)
    Xf = X.reshape(B * O, *X.shape[2:])
    if camera_steps > 0:
        cams.requires_grad_(True)
        opt = torch.optim.Adam([cams], lr=lr)
        for _ in range(camera_steps):
            opt.zero_grad(set_to_none=True)
            L.prior_loss(flow, feats, Xf, cams, reduction).sum().backward()
            opt.step()
    with torch.no_grad():
        out = L.prior_loss(flow, feats, Xf, cams.detach(), reduction)
    return out.reshape(B, O).double().numpy()


def landscape_share(curves: np.ndarray, offsets: np.ndarray, within_m: float = 0.10) -> dict:
    """``{"share_min_within_10cm", "median_abs_min_offset_cm", "frames"}`` of ``(B, O)`` landscapes over
    ``offsets (O,)`` metres."""
    argmin = np.asarray(offsets)[np.argmin(np.asarray(curves), 1)]
    return {
        "share_min_within_10cm": float(np.mean(np.abs(argmin) <= within_m + 1e-9)),
        "median_abs_min_offset_cm": float(100 * np.median(np.abs(argmin))),
        "frames": int(len(argmin)),
    }


def _own_train_frames(category, flow_path, train, crop, seed, cache: dict):
    """The fit inputs and true layouts ``(inp, layouts, centres)`` of a flow's own train frames: the interaction
    frames of the train videos in ``train["annotations"]`` that the flow did not hold out (its metadata's
    ``validation_videos``); read once per (crop size, held-out set)."""
    held = tuple(sorted(flow_metadata(flow_path).get("validation_videos") or []))
    if (crop, held) not in cache:
        own = [p for p in train["annotations"] if video_of_table(p) not in held]
        inp = load_fit_inputs(category, own, train["detections"], train["frames"], crop, 4, seed)
        X, C = true_layouts(train["truth"], inp.video, inp.frame_id)
        cache[(crop, held)] = (inp, torch.as_tensor(X), torch.as_tensor(C))
    return cache[(crop, held)]


def landscape_figure(offsets, curves: dict, path, title: str = "") -> None:
    """One panel per flow: median (line) and quartiles (band) over frames of each ``(B, O)`` curve, each shifted to
    its value at offset 0.

    Args:
        curves: ``{(flow label, curve label): (B, O) array}``, e.g. ``("default", "cameras fixed")``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = 100 * np.asarray(offsets, dtype=np.float64)
    i0 = int(np.argmin(np.abs(x)))
    panels = list(dict.fromkeys(k[0] for k in curves))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for (flow, label), c in curves.items():
            if flow != panel:
                continue
            c = np.asarray(c, dtype=np.float64)
            rel = c - c[:, i0 : i0 + 1]
            q1, med, q3 = np.percentile(rel, [25, 50, 75], axis=0)
            ax.plot(x, med, label=label)
            ax.fill_between(x, q1, q3, alpha=0.2)
        ax.axvline(0, c="k", lw=0.8, ls=":")
        ax.axhline(0, c="k", lw=0.5)
        ax.set_title(f"flow: {panel}", fontsize=9)
        ax.set_xlabel("object along the test camera's ray (cm)")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("L_prior - L_prior(truth): median, quartiles")
    fig.suptitle(title or "prior landscape along the ambiguous coordinate (image unchanged)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def category_prior_diagnosis(
    category: str,
    flows: dict,
    annotation_paths,
    detections,
    frames,
    truth,
    out_json,
    out_png,
    offsets_cm=(-50, 50, 10),
    virtual_cameras: int = 8,
    reduction: str = "per_dim",
    camera_steps: int = 30,
    lr: float = 0.02,
    seed: int = 0,
    train: dict | None = None,
) -> dict:
    """The two direct measures of each flow on a category's test frames (synthetic world: needs the truth).

    Args:
        flows: ``{label: flow path}``, e.g. the default flow and an unconditioned variant.
        annotation_paths, detections, frames: the test frames as the fit reads them (``{video: table}`` maps).
        truth: ``{video: truth table}`` of the test videos.
        offsets_cm: ``(low, high, step)`` of the landscape, centimetres.
        train: the train videos' ``{"annotations": [paths], "detections", "frames", "truth": {video: path}}``
            (a diagnostic that reads the train truth): each flow's landscape on its own train frames too.
    Returns (and writes to ``out_json``): per flow, the mean and median NLL of the true items (nats), the median
    landscape minimum's offset (cm) with and without optimised cameras, the share of frames whose minimum lies
    within 10 cm of the truth, and the median rise of the landscape at +-50 cm over its value at the truth; with
    ``train``, ``train_landscape_{fixed, optimised}`` (:func:`landscape_share`) on the flow's own train frames.
    """
    import json

    lo, hi, step = offsets_cm
    offsets = np.arange(lo, hi + step / 2, step) / 100.0
    i0 = int(np.argmin(np.abs(offsets)))
    out, curves = {"category": category, "offsets_cm": (100 * offsets).round(6).tolist(), "flows": {}}, {}
    inputs = {}  # the test frames (and the truth) by crop size: read once for flows that share it
    train_inputs: dict = {}  # the flows' own train frames, by crop size and held-out videos
    for label, path in flows.items():
        flow = load_flow(path).double().eval()
        for p in flow.parameters():
            p.requires_grad_(False)
        crop = flow.config.image_size if flow.config.condition == "image" else None
        if crop not in inputs:
            inp = load_fit_inputs(category, annotation_paths, detections, frames, crop, 4, seed)
            inputs[crop] = (inp, *map(torch.as_tensor, true_layouts(truth, inp.video, inp.frame_id)))
        inp, X, C = inputs[crop]
        if flow.config.condition == "archetype":
            add_truth(inp, truth, archetype=True)
        feats = condition_features(flow, inp)
        nll = true_item_nll(flow, feats, X, C).numpy()
        rec = {
            "frames": len(inp),
            "true_item_nll_mean": float(nll.mean()),
            "true_item_nll_median": float(np.median(nll)),
            "condition": flow.config.condition,
        }
        for steps, tag in ((0, "fixed"), (camera_steps, "optimised")):
            c = prior_landscape(flow, feats, X, NUM_JOINTS, C, offsets, virtual_cameras, seed, reduction, steps, lr)
            curves[(label, f"cameras {tag}")] = c
            argmin = 100 * offsets[np.argmin(c, 1)]
            rec[f"landscape_{tag}"] = {
                "median_abs_min_offset_cm": float(np.median(np.abs(argmin))),
                "median_min_offset_cm": float(np.median(argmin)),
                "share_min_within_10cm": float(np.mean(np.abs(argmin) <= 10 + 1e-9)),
                "median_rise_at_-50cm": float(np.median(c[:, 0] - c[:, i0])),
                "median_rise_at_+50cm": float(np.median(c[:, -1] - c[:, i0])),
            }
        if train is not None and train.get("truth"):
            tinp, tX, tC = _own_train_frames(category, path, train, crop, seed, train_inputs)
            if flow.config.condition == "archetype":
                add_truth(tinp, train["truth"], archetype=True)
            tfeats = condition_features(flow, tinp)
            for steps, tag in ((0, "fixed"), (camera_steps, "optimised")):
                c = prior_landscape(
                    flow, tfeats, tX, NUM_JOINTS, tC, offsets, virtual_cameras, seed, reduction, steps, lr
                )
                rec[f"train_landscape_{tag}"] = landscape_share(c, offsets)
        out["flows"][label] = rec
    landscape_figure(offsets, curves, out_png, title=f"{category}: L_prior ({reduction}) along the test camera's ray")
    with atomic_path(out_json) as tmp:
        with open(tmp, "w") as f:
            json.dump(out, f, indent=1)
    return out
