"""The flow stage of the DAG: train a category's conditional flow on its KNN clusters, ``flow/{category}.pt``,
with a training-curve PNG and a PNG of virtual cameras sampled for a test image.

Supervision ``2d-knn`` (the paper's method) takes neighbours from the KNN table; the ``2d-gt`` and ``3d``
ablations need the KNN table built in ``gt`` mode or virtual views of the true layouts (not wired yet).
"""

from __future__ import annotations

import logging
import os
from typing import Callable, Sequence

import numpy as np

from hoi.annotate.table import SCHEMA as ANNOTATION_SCHEMA
from hoi.flow.crop import square_crop
from hoi.flow.model import FlowConfig, item_dim, save_flow
from hoi.flow.train import FlowData, TrainConfig, plot_curve, train_flow
from hoi.io import read_table

log = logging.getLogger(__name__)


class _FrameImages:
    """Decoded frames by (video, frame_id), read lazily from ``frames/{category}/{video}.parquet``."""

    def __init__(self, frames_dir):
        self.dir, self.cache = frames_dir, {}

    def __call__(self, video: str, frame_id: int) -> np.ndarray:
        from hoi.frames import decode_jpeg, read_frames

        if video not in self.cache:
            self.cache[video] = read_frames(os.path.join(self.dir, f"{video}.parquet"))
        fr = self.cache[video]
        hit = np.flatnonzero(fr.frame_id == int(frame_id))
        if not len(hit):
            raise ValueError(f"{self.dir}/{video}.parquet: no frame {frame_id}")
        return decode_jpeg(fr.jpeg[int(hit[0])])


def _boxes(annotation_paths: Sequence) -> dict:
    out = {}
    for p in annotation_paths:
        a, _ = read_table(p, ANNOTATION_SCHEMA, columns=["video", "frame_id", "kept", "person_box", "object_box", "x25d"])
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


def category_flow(category: str, knn_path, train_annotations: Sequence, test_annotations: Sequence, frames_dir,
                  out_path, curve_path, settings: dict, seed: int = 0, checkpoint_path=None, cameras_path=None,
                  callback: Callable | None = None, num_threads: int | None = None) -> dict:
    """Train the category's flow on its KNN clusters (``2d-knn``), validate on the test videos, save it."""
    from hoi.knn.stage import read_knn

    if settings["supervision"] != "2d-knn":
        raise NotImplementedError(f"{category}: supervision {settings['supervision']!r} is not wired into the DAG yet")
    if not os.path.exists(knn_path):
        raise FileNotFoundError(f"{category}: KNN table {knn_path} is missing; run the knn stage first")
    knn, meta = read_knn(knn_path)
    S = settings["image_size"]
    images = _FrameImages(frames_dir)
    train_boxes = _boxes(train_annotations)
    X = np.array(knn["x25d"], dtype=np.float32)  # a writable copy (torch.from_numpy needs one)
    n_items = len(X)
    if n_items < settings["batch_size"] + 1:
        raise ValueError(f"{category}: {n_items} KNN items, too few to train a flow with batch size "
                         f"{settings['batch_size']} (render more videos or lower flow.batch_size)")
    need_crops = settings["condition"] == "image"
    crops = (np.stack([_crop(images, train_boxes, v, f, "flip" in k, S)
                       for v, f, k in zip(knn["video"], knn["frame_id"], knn["kind"])]) if need_crops else None)
    nb = np.asarray(knn["neighbours"], dtype=np.int64)
    dist = np.nan_to_num(np.asarray(knn["distances"], dtype=np.float32), nan=np.inf)
    train = FlowData(x=X, crops=crops, neighbours=nb, distances=np.where(nb >= 0, dist, np.inf).astype(np.float32))
    test_boxes = _boxes(test_annotations)
    if not test_boxes:
        raise ValueError(f"{category}: no kept test frames to validate the flow on")
    keys = sorted(test_boxes)
    vx = np.stack([test_boxes[k][2] for k in keys]).astype(np.float32)
    vcrops = np.stack([_crop(images, test_boxes, v, f, False, S) for v, f in keys]) if need_crops else None
    val = FlowData(x=vx, crops=vcrops, neighbours=np.zeros((len(vx), 0), np.int64), distances=np.zeros((len(vx), 0), np.float32))
    n_obj = X.shape[1] - 1 - 22
    model_cfg = FlowConfig(dim=item_dim(n_obj), condition=settings["condition"], coupling=settings["coupling"],
                           depth=settings["depth"], width=settings["width"], image_size=S)
    train_cfg = TrainConfig(batch_size=settings["batch_size"], epochs=settings["epochs"], max_steps=settings["max_steps"],
                            lr=settings["lr"], log_every=settings["log_every"], checkpoint_every=settings["checkpoint_every"],
                            seed=seed, neighbours_per_anchor=settings["neighbours_per_anchor"])
    res = train_flow(train, val, model_cfg, train_cfg, checkpoint_path=checkpoint_path, curve_path=curve_path,
                     callback=callback, num_threads=num_threads)
    if cameras_path is not None:
        cond = vcrops[:1] if need_crops else (vx[:1] if settings["condition"] == "keypoints" else None)
        summary_cams = camera_figure(res.model, cond, X[:, -1], cameras_path,
                                     title=f"{category}: cameras sampled for test frame {keys[0][0]}:{keys[0][1]}")
    else:
        summary_cams = {}
    save_flow(res.model, out_path, metadata={"category": category, "settings": settings, "knn_mode": meta.get("mode"),
                                             "steps": res.steps, "keypoint_names": meta.get("keypoint_names")})
    h = res.history
    first = next((r for r in h if r.get("val_nll") is not None), {})
    last = next((r for r in reversed(h) if r.get("val_nll") is not None), {})
    summary = {"steps": res.steps, "seconds": res.seconds, "steps_per_s": res.steps_per_s, "items": n_items,
               "val_frames": len(vx), "val_nll_first": first.get("val_nll"), "val_nll_last": last.get("val_nll"),
               "train_nll_last": h[-1].get("train_nll") if h else None, "resumed_from": res.resumed_from or 0,
               **summary_cams}
    log.info("%s: %s", category, summary)
    return summary


def camera_figure(model, cond, train_t_cam: np.ndarray, path, n_samples: int = 200, title: str = "") -> dict:
    """Top and side views of camera centres sampled from the flow for one test image, over the train cameras.

    Args:
        cond: the condition of one test frame (e.g. ``(1, S, S, 3)`` uint8 crop, or None for ``none``).
        train_t_cam: ``(N, 3)`` camera centres of the train items (body frame).
    Returns: the spread (std, metres) of the sampled camera centres.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    from hoi.io import atomic_path

    with torch.no_grad():
        s = model.sample(n_samples, cond).reshape(n_samples, -1, 3)[:, -1].cpu().numpy()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.5))
    for ax, (a, b, la, lb) in zip(axes, ((0, 2, "x (body left)", "z (body front)"), (0, 1, "x (body left)", "y (up)"))):
        ax.scatter(train_t_cam[:, a], train_t_cam[:, b], s=6, c="0.7", label="train cameras")
        ax.scatter(s[:, a], s[:, b], s=8, c="tab:red", alpha=0.6, label="sampled for the test image")
        ax.scatter([0], [0], marker="*", s=150, c="k", label="pelvis")
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].legend(loc="best", fontsize=7)
    fig.suptitle(title or "virtual cameras sampled from the flow")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return {"sampled_camera_std_m": float(np.linalg.norm(s.std(0))), "train_camera_std_m": float(np.linalg.norm(train_t_cam.std(0)))}
