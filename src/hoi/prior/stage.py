"""The prior stage of the DAG (the paper's "Prior Learning with Normalizing Flow"): train a category's conditional
flow on its KNN clusters, ``flow/{category}.pt``, with a training-curve PNG and a PNG of virtual cameras sampled
for a held-out frame.

Only train videos are read: a seeded choice of whole train videos (``validation_videos``) is held out, with every
copy of their items: the validation curve is measured on them (and, with ``patience`` / ``select_best``, early
stopping and the kept weights), and the validation fits (:mod:`hoi.fit.validation`) fit them.

Supervision (:mod:`hoi.settings.flow`): ``2d-knn`` (the paper's method) takes neighbours from the KNN table;
the ``2d-gt`` ablation from the KNN table built in ``gt`` mode; ``3d`` from virtual views of the true 3D layouts of
the synthetic world. The saved weights are the last ones by default (:class:`hoi.flow.TrainConfig`).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from hoi.flow.crop import square_crop
from hoi.flow.model import FlowConfig, item_dim, save_flow
from hoi.flow.train import FlowData, TrainConfig, train_flow
from hoi.io import atomic_path, read_table
from hoi.items.augment import anchor_layouts, item_keypoint_names, item_permutations
from hoi.items.views import true_items, virtual_views
from hoi.seeding import rng as make_rng
from hoi.settings.flow import SUPERVISIONS, check_supervision, split_settings
from hoi.tables.annotations import SCHEMA as ANNOTATION_SCHEMA
from hoi.tables.frames import decode_jpeg, read_frames
from hoi.tables.joints import NUM_JOINTS
from hoi.tables.knn import read_knn
from hoi.tables.truth import archetype_labels, true_layouts, truth_archetypes, truth_labels

log = logging.getLogger(__name__)


class _FrameImages:
    """Decoded frames by (video, frame_id), read lazily from the frames tables ``{video: path}``."""

    def __init__(self, frames: Mapping):
        self.frames, self.cache = dict(frames or {}), {}

    def __call__(self, video: str, frame_id: int) -> np.ndarray:

        if video not in self.frames:
            raise ValueError(f"no frames table for video {video!r}")
        if video not in self.cache:
            self.cache[video] = read_frames(self.frames[video])
        fr = self.cache[video]
        hit = np.flatnonzero(fr.frame_id == int(frame_id))
        if not len(hit):
            raise ValueError(f"{self.frames[video]}: no frame {frame_id}")
        return decode_jpeg(fr.jpeg[int(hit[0])])


def _boxes(annotation_paths: Sequence) -> dict:
    out = {}
    for p in annotation_paths:
        a, _ = read_table(
            p, ANNOTATION_SCHEMA, columns=["video", "frame_id", "kept", "person_box", "object_box", "x25d"]
        )
        for i, v in enumerate(a["video"]):
            if a["kept"][i]:
                out[(v, int(a["frame_id"][i]))] = (a["person_box"][i], a["object_box"][i], a["x25d"][i])
    return out


def _crop(images, boxes, video, frame_id, flip: bool, size: int) -> np.ndarray:
    pb, ob, _ = boxes[(video, int(frame_id))]
    img = images(video, frame_id)
    if flip:  # a mirrored item sees the mirrored image: mirror the boxes too
        W = img.shape[1]
        img = img[:, ::-1]
        pb = np.array([W - pb[2], pb[1], W - pb[0], pb[3]])
        ob = np.array([W - ob[2], ob[1], W - ob[0], ob[3]]) if np.isfinite(ob).all() else ob
    return square_crop(np.ascontiguousarray(img), pb, ob if np.isfinite(ob).all() else None, size=size)


#: where flow jobs keep their resume checkpoints: outside the results tree (not a declared output, which Snakemake
#: would delete before a rerun), under the working directory.
CHECKPOINT_DIR = Path(".hoi") / "checkpoints"


def checkpoint_path(model_path) -> Path:
    """The resume checkpoint of the flow written to ``model_path``: ``.hoi/checkpoints/<model_path>.checkpoint.pt``
    (an absolute ``model_path`` without its root). A rerun after a kill resumes from it
    (:func:`hoi.flow.train.train_flow` checks that data and settings match)."""
    p = Path(model_path)
    rel = p.relative_to(p.anchor) if p.is_absolute() else p
    return CHECKPOINT_DIR / rel.with_name(rel.stem + ".checkpoint.pt")


def virtual_view_data(
    category: str, knn: dict, meta: dict, truth: Mapping | None, n_views: int, seed: int
) -> tuple[np.ndarray, np.ndarray, dict]:
    """``3d`` supervision: ``n_views`` virtual views of each KNN row's true 3D keypoints.

    The virtual camera centres (body frame) are drawn from the camera distribution of the train annotations: each
    view takes the annotated camera centre ``t_cam`` of a random train item (the last row of its 2.5D item), so the
    3D supervision sees the same viewpoints as the 2D ones, not the world's camera settings. Returns
    ``(pool (N * V, n + 1, 3), neighbours (N, V), summary)``; the row ``i``'s views are
    ``pool[i * V:(i + 1) * V]``.
    """

    if not truth:
        raise FileNotFoundError(f"{category}: supervision '3d' needs the train videos' truth tables, got none")
    if int(n_views) != n_views or n_views < 1:
        raise ValueError(f"{category}: virtual_views must be a positive integer, got {n_views}")
    names = meta.get("keypoint_names") or list(item_keypoint_names(category))
    ks = meta.get("settings", {})
    perms = item_permutations(category) if ks.get("permutations", True) else None
    video = np.asarray(knn["video"]).astype(str)
    frame_id = np.asarray(knn["frame_id"], dtype=np.int64)
    x25d = np.asarray(knn["x25d"], dtype=np.float64)
    L, _ = true_layouts(truth, video, frame_id)
    if L.shape[1] + 1 != x25d.shape[1]:
        raise ValueError(f"{category}: the ground truth has {L.shape[1]} keypoints, the KNN items {x25d.shape[1] - 1}")
    layouts = anchor_layouts(L, knn["kind"], names, perms)
    train_cams = x25d[:, -1]  # (N, 3): every train item's annotated camera centre, flips included
    rng = make_rng(seed, "flow", "virtual-views", category)
    centres = train_cams[rng.integers(len(train_cams), size=(len(layouts), n_views))]
    views = virtual_views(layouts, centres)  # (N, V, n + 1, 3)
    N = len(views)
    pool = views.reshape(N * n_views, *views.shape[2:])
    nb = np.arange(N * n_views, dtype=np.int64).reshape(N, n_views)
    return (
        pool,
        nb,
        {
            "virtual_views": int(n_views),
            "virtual_camera_distance_m": float(np.median(np.linalg.norm(train_cams, axis=-1))),
        },
    )


def _archetype_labels(truth: Mapping, video, frame_id, kind) -> np.ndarray:
    """The ``archetype`` condition of items (:func:`hoi.tables.truth.archetype_labels`): the true archetype of
    each item's frame, mirrored for the ``flip`` rows."""

    arch, _ = truth_labels(truth, np.asarray(video).astype(str), np.asarray(frame_id, dtype=np.int64))
    return archetype_labels(truth_archetypes(truth), arch, ["flip" in str(k) for k in kind])


def subset_knn(knn: dict, keep: np.ndarray) -> dict:
    """The KNN table's rows where ``keep``, neighbour indices renumbered (neighbours left out become -1)."""
    keep = np.asarray(keep, dtype=bool)
    new = np.full(len(keep), -1, dtype=np.int64)
    new[keep] = np.arange(int(keep.sum()))
    out = {}
    for k, v in knn.items():
        out[k] = v[keep] if isinstance(v, np.ndarray) else [x for x, m in zip(v, keep) if m]
    nb = np.asarray(out["neighbours"], dtype=np.int64)
    out["neighbours"] = np.where(nb >= 0, new[np.clip(nb, 0, None)], -1)
    dist = np.asarray(out["distances"], dtype=np.float64)
    out["distances"] = np.where(out["neighbours"] >= 0, dist, np.nan)
    return out


def validation_videos(knn: dict, n: int, seed: int, category: str, min_train: int = 2) -> list[str]:
    """The train videos held out to validate the flow on: ``n`` whole videos, a seeded choice among those with
    items in the KNN table (sorted). Their items and every copy of them (flips, relabellings) leave the training
    set; the test videos are never read (no test data chooses the model). ``n = 0``: no validation.

    With fewer than ``n + min_train`` videos, as many are held out as leave ``min_train`` to train on (none for
    ``min_train`` videos or fewer: the flow then keeps its last weights), with a warning.
    """

    if n <= 0:
        return []
    vids = sorted(set(np.asarray(knn["video"]).astype(str).tolist()))
    if len(vids) < n + min_train:
        fewer = max(0, len(vids) - min_train)
        log.warning(
            "%s: %d train videos with kept frames, too few to hold %d out for validation and train on %d; "
            "holding %d out%s",
            category,
            len(vids),
            n,
            min_train,
            fewer,
            " (no validation: the last weights are kept)" if fewer == 0 else "",
        )
        n = fewer
        if n == 0:
            return []
    pick = make_rng(seed, "flow", "holdout", category).choice(len(vids), size=n, replace=False)
    return sorted(vids[int(i)] for i in pick)


def category_flow(
    category: str,
    knn_path,
    train_annotations: Sequence,
    frames: Mapping[str, str | os.PathLike] | None,
    out_path,
    curve_path,
    settings: dict,
    seed: int = 0,
    checkpoint_path=None,
    cameras_path=None,
    callback: Callable | None = None,
    num_threads: int | None = None,
    truth: Mapping[str, str | os.PathLike] | None = None,
    encoder_weights: str | os.PathLike | None = None,
) -> dict:
    """Train the category's flow on its train videos, validate on held-out train videos, save the weights.

    ``settings["validation_videos"]`` whole train videos (:func:`validation_videos`) are the validation set: early
    stopping and the best-validation weights, where set, are chosen on them, never on the test videos, which this
    function does not read. ``settings["supervision"]`` picks the neighbours (:mod:`hoi.settings.flow`): ``2d-knn`` and
    ``2d-gt`` from the KNN table at ``knn_path`` (built in the matching mode), ``3d`` virtual views of the true 3D
    keypoints of the table's rows (needs ``truth``, the train videos' truth tables), seen from the train
    annotations' cameras. ``frames``: ``{video: frames table}`` of the train videos (for the image crops), and
    ``truth`` ``{video: truth table}`` (read only by ``3d`` and the oracles). ``encoder_weights``: a torchvision
    ResNet state dict, the pretrained start of a ResNet image encoder (``settings["encoder"]``).

    (Over 100 lines with this documentation; the code, under 100, assembles the train and validation data, trains,
    draws the camera figure and saves: each a call of its own.)
    """

    supervision = settings.get("supervision", "2d-knn")
    if supervision not in SUPERVISIONS:  # before the other settings are looked at
        raise ValueError(f"{category}: unknown flow supervision {supervision!r}; choose one of {list(SUPERVISIONS)}")
    model_kw, train_kw = split_settings(settings)
    knn, meta = _checked_knn(category, knn_path, settings, supervision, truth)
    S = model_kw.get("image_size", FlowConfig.image_size)
    condition = model_kw.get("condition", FlowConfig.condition)
    oracle = settings.get("annotations", "annotated") == "oracle"
    if condition == "archetype":
        model_kw = {**model_kw, "n_archetypes": len(truth_archetypes(truth))}
    images = _FrameImages(frames)
    train_boxes = _boxes(train_annotations)
    held = validation_videos(knn, int(settings.get("validation_videos", 1)), seed, category)
    if held:
        knn = subset_knn(knn, ~np.isin(np.asarray(knn["video"]).astype(str), held))
    val_boxes = {k: b for k, b in train_boxes.items() if k[0] in held}
    if oracle and val_boxes:  # the held-out items are the true items too
        vk = sorted(val_boxes)
        true = true_items(truth, [k[0] for k in vk], [k[1] for k in vk])
        val_boxes = {k: (*val_boxes[k][:2], x) for k, x in zip(vk, true)}
    X = np.array(knn["x25d"], dtype=np.float32)  # a writable copy (torch.from_numpy needs one)
    n_items = len(X)
    batch_size = train_kw.get("batch_size", TrainConfig.batch_size)
    if n_items < batch_size + 1:
        raise ValueError(
            f"{category}: {n_items} KNN items, too few to train a flow with batch size "
            f"{batch_size} (render more videos or lower flow.batch_size)"
        )
    need_crops = condition == "image"
    crops = (
        np.stack(
            [
                _crop(images, train_boxes, v, f, "flip" in k, S)
                for v, f, k in zip(knn["video"], knn["frame_id"], knn["kind"])
            ]
        )
        if need_crops
        else None
    )
    labels = _archetype_labels(truth, knn["video"], knn["frame_id"], knn["kind"]) if condition == "archetype" else None
    n_views = int(settings.get("virtual_views", 16))
    train, extra = _train_data(category, knn, meta, X, crops, labels, supervision, truth, n_views, seed)
    keys = sorted(val_boxes)
    val = _validation_data(keys, val_boxes, images, S, condition, truth) if keys else None
    if val is None:  # no validation: no early stopping, the last weights
        train_kw = {**train_kw, "patience": None}
    n_obj = X.shape[1] - 1 - NUM_JOINTS
    model_cfg = FlowConfig(dim=item_dim(n_obj), **model_kw)
    train_cfg = TrainConfig(seed=seed, **train_kw)
    res = train_flow(
        train,
        val,
        model_cfg,
        train_cfg,
        checkpoint_path=checkpoint_path,
        curve_path=curve_path,
        callback=callback,
        num_threads=num_threads,
        encoder_weights=encoder_weights,
        progress_desc=f"flow {category}",
    )
    summary_cams = {}
    if cameras_path is not None:
        summary_cams = _frame_cameras(category, res.model, condition, X, train, val, keys, knn, cameras_path)
    save_flow(
        res.model,
        out_path,
        metadata={
            "category": category,
            "settings": settings,
            "knn_mode": meta.get("mode"),
            "supervision": supervision,
            "steps": res.steps,
            "best_step": res.best_step,
            "best_val_nll": res.best_val_nll,
            "validation_videos": held,
            "keypoint_names": meta.get("keypoint_names"),
        },
    )
    summary = {**_training_summary(res, n_items, len(keys), held), **extra, **summary_cams}
    log.info("%s: %s", category, summary)
    return summary


def _checked_knn(category: str, knn_path, settings: dict, supervision: str, truth) -> tuple[dict, dict]:
    """The KNN table a flow job trains on, ``(columns, metadata)``, after checking that it exists, that its mode
    fits the supervision, and that the oracle settings have what they need (the truth, the true items' table)."""
    if not os.path.exists(knn_path):
        raise FileNotFoundError(f"{category}: KNN table {knn_path} is missing; run the knn stage first")
    knn, meta = read_knn(knn_path)
    check_supervision(supervision, meta.get("mode"), f"{category}: ")
    condition = settings.get("condition", FlowConfig.condition)
    oracle = settings.get("annotations", "annotated") == "oracle"
    if (oracle or condition == "archetype") and not truth:
        raise FileNotFoundError(
            f"{category}: the flow's oracle settings (annotations {settings.get('annotations')!r},"
            f" condition {condition!r}) need the train videos' truth tables, got none"
        )
    if oracle and meta.get("settings", {}).get("annotations", "annotated") != "oracle":
        raise ValueError(
            f"{category}: annotations 'oracle' needs the KNN table built on the true items "
            f"(knn/oracle/{category}.parquet), got {knn_path}"
        )
    return knn, meta


def _frame_cameras(category: str, model, condition: str, X: np.ndarray, train, val, keys, knn: dict, path) -> dict:
    """The figure of virtual cameras sampled for one validation frame (or, without validation, the first train
    anchor): never a test frame (:func:`camera_figure`). ``X``: ``(N, n + 1, 3)`` the train anchors."""
    d = val if val is not None else train
    cond = {"image": d.crops, "keypoints": d.x, "archetype": d.labels}.get(condition)
    cond = None if cond is None else cond[:1]
    if val is not None:
        t_cam, name = val.x[0].reshape(-1, 3)[-1], f"held-out frame {keys[0][0]}:{keys[0][1]}"
    else:
        t_cam, name = X[0, -1], f"train frame {knn['video'][0]}:{knn['frame_id'][0]}"
    title = f"{category}: cameras sampled for {name}"
    return camera_figure(model, cond, X[:, -1], path, title=title, frame_t_cam=t_cam)


def _train_data(
    category: str, knn: dict, meta: dict, X, crops, labels, supervision: str, truth, n_views: int, seed: int
) -> tuple[FlowData, dict]:
    """The training data of the flow: the KNN table's anchors ``X`` with their neighbours (``2d-knn``, ``2d-gt``)
    or with ``n_views`` virtual views of their true layouts (``3d``), and a summary of the neighbourhoods."""
    if supervision == "3d":
        pool, nb, extra = virtual_view_data(category, knn, meta, truth, n_views, seed)
        zero = np.zeros(nb.shape, np.float32)
        return FlowData(x=X, crops=crops, neighbours=nb, distances=zero, pool=pool, labels=labels), extra
    nb = np.asarray(knn["neighbours"], dtype=np.int64)
    dist = np.nan_to_num(np.asarray(knn["distances"], dtype=np.float32), nan=np.inf)
    extra = {"neighbours_valid_fraction": float((nb >= 0).mean()) if nb.size else 0.0}
    if nb.size and not (nb >= 0).any():
        # e.g. the gt grouping of a tiny world where no archetype is seen in two train videos
        log.warning(
            "%s: the KNN table (%s mode) has no neighbour at all; training on the anchors alone",
            category,
            meta.get("mode"),
        )
        nb, dist = nb[:, :0], dist[:, :0]
    dist = np.where(nb >= 0, dist, np.inf).astype(np.float32)
    return FlowData(x=X, crops=crops, neighbours=nb, distances=dist, labels=labels), extra


def _validation_data(keys: Sequence, val_boxes: dict, images, S: int, condition: str, truth) -> FlowData:
    """The held-out train videos' frames ``keys`` (``(video, frame_id)``), each its own item without neighbours."""
    vx = np.stack([val_boxes[k][2] for k in keys]).astype(np.float32)
    vcrops = np.stack([_crop(images, val_boxes, v, f, False, S) for v, f in keys]) if condition == "image" else None
    vlabels = (
        _archetype_labels(truth, [k[0] for k in keys], [k[1] for k in keys], ["orig"] * len(keys))
        if condition == "archetype"
        else None
    )
    return FlowData(
        x=vx,
        crops=vcrops,
        neighbours=np.zeros((len(vx), 0), np.int64),
        distances=np.zeros((len(vx), 0), np.float32),
        labels=vlabels,
    )


def _training_summary(res, n_items: int, val_frames: int, held: Sequence[str]) -> dict:
    """The figures of a training run for the log and MLflow."""
    h = res.history
    first = next((r for r in h if r.get("val_nll") is not None), {})
    last = next((r for r in reversed(h) if r.get("val_nll") is not None), {})
    return {
        "steps": res.steps,
        "seconds": res.seconds,
        "steps_per_s": res.steps_per_s,
        "items": n_items,
        "val_frames": val_frames,
        "validation": ",".join(held),
        "val_nll_first": first.get("val_nll"),
        "val_nll_last": last.get("val_nll"),
        "val_nll_best": res.best_val_nll,
        "best_step": res.best_step,
        "stopped_early": res.stopped_early,
        "train_nll_last": h[-1].get("train_nll") if h else None,
        "resumed_from": res.resumed_from or 0,
    }


def camera_figure(
    model,
    cond,
    train_t_cam: np.ndarray,
    path,
    n_samples: int = 200,
    title: str = "",
    frame_t_cam: np.ndarray | None = None,
) -> dict:
    """Top and side views of camera centres sampled from the flow for one image, over the train cameras.

    Args:
        cond: the condition of one frame (e.g. ``(1, S, S, 3)`` uint8 crop, or None for ``none``).
        train_t_cam: ``(N, 3)`` camera centres of the train items (body frame).
        frame_t_cam: ``(3,)`` the frame's own (annotated) camera centre, drawn as a cross.
    Returns: the spread (norm of the per-axis std, metres) of the sampled and of the train camera centres, and the
        median angle (degrees, around the vertical) between a sampled centre and the frame's own.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    with torch.no_grad():
        s = model.sample(n_samples, cond, generator=torch.Generator().manual_seed(0))
        s = s.reshape(n_samples, -1, 3)[:, -1].cpu().numpy()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.5))
    for ax, (a, b, la, lb) in zip(axes, ((0, 2, "x (body left)", "z (body front)"), (0, 1, "x (body left)", "y (up)"))):
        ax.scatter(train_t_cam[:, a], train_t_cam[:, b], s=6, c="0.7", label="train cameras")
        ax.scatter(s[:, a], s[:, b], s=8, c="tab:red", alpha=0.6, label="sampled for the test image")
        ax.scatter([0], [0], marker="*", s=150, c="k", label="pelvis")
        if frame_t_cam is not None:
            ax.scatter(
                [frame_t_cam[a]], [frame_t_cam[b]], marker="X", s=120, c="tab:blue", label="the frame's own camera"
            )
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].legend(loc="best", fontsize=7)
    fig.suptitle(title or "virtual cameras sampled from the flow")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    out = {
        "sampled_camera_std_m": float(np.linalg.norm(s.std(0))),
        "train_camera_std_m": float(np.linalg.norm(train_t_cam.std(0))),
    }
    if frame_t_cam is not None:
        az = lambda t: np.arctan2(t[..., 0], t[..., 2])  # noqa: E731 - azimuth around the body's vertical axis
        d = np.angle(np.exp(1j * (az(s) - az(np.asarray(frame_t_cam)))))
        out["sampled_camera_azimuth_error_deg"] = float(np.degrees(np.median(np.abs(d))))
    return out
