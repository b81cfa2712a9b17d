"""The KNN stage of the DAG: group a category's train frames into clusters of other views of the same
interaction, ``knn/{category}.parquet``, with a gallery PNG and, on the synthetic world, purity figures."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence

import numpy as np

from hoi.io import read_table, write_table
from hoi.items.augment import anchor_layouts, augment, item_keypoint_names, item_permutations
from hoi.items.views import true_items
from hoi.knn.descent import nn_descent
from hoi.knn.gt import grouping_stats, gt_neighbours
from hoi.tables.annotations import SCHEMA as ANNOTATION_SCHEMA
from hoi.tables.frames import decode_jpeg, read_frames
from hoi.tables.knn import SCHEMA, VERSION
from hoi.tables.truth import truth_labels
from hoi.viz import write_png
from hoi.viz.contact_sheet import contact_sheet

log = logging.getLogger(__name__)


def load_train_items(annotation_paths: Sequence[str | os.PathLike]) -> dict:
    """Kept frames of the given annotation tables: ``x25d (N, n + 1, 3)``, ``video (N,)``, ``frame_id (N,)``."""
    xs, vids, fids = [], [], []
    for p in annotation_paths:
        a, _ = read_table(p, ANNOTATION_SCHEMA, columns=["video", "frame_id", "kept", "x25d"])
        k = np.asarray(a["kept"], dtype=bool)
        xs.append(a["x25d"][k])
        vids += [v for v, keep in zip(a["video"], k) if keep]
        fids.append(np.asarray(a["frame_id"])[k])
    if not xs or sum(len(x) for x in xs) == 0:
        raise ValueError(f"no kept train frames in {len(annotation_paths)} annotation tables")
    return {"x25d": np.concatenate(xs), "video": np.array(vids), "frame_id": np.concatenate(fids)}


def category_knn(
    category: str,
    annotation_paths: Sequence,
    out_path,
    settings: dict,
    seed: int = 0,
    truth: Mapping | None = None,
    n_threads: int | None = None,
) -> tuple[dict, dict]:
    """Group a category's train items (with flips and symmetric relabellings) and write the KNN table.

    ``settings["annotations"] == "oracle"`` (synthetic world, the prior diagnosis) groups the frames' true 2.5D items
    (:func:`hoi.items.views.true_items`) instead of the annotated ones.

    Returns ``(summary, table columns)``; the summary has the search statistics and, with ``truth``
    (``{video: truth table}``), purity (neighbours of the same archetype) and the share of neighbours from another
    video, with chance levels.
    """
    items = load_train_items(annotation_paths)
    if settings.get("annotations", "annotated") == "oracle":  # the prior diagnosis: the true items of the same frames
        if not truth:
            raise ValueError(f"{category}: knn annotations 'oracle' need the train videos' truth tables")
        items["x25d"] = true_items(truth, items["video"], items["frame_id"])
    names = item_keypoint_names(category)
    perms = item_permutations(category) if settings["permutations"] else None
    mode = settings["mode"]
    X, source, kind = augment(items["x25d"], names, perms, flip=settings["flip"])
    video = items["video"][source]
    frame_id = items["frame_id"][source]
    if mode == "gt":
        if not truth:
            raise ValueError(f"{category}: knn mode 'gt' needs the train videos' truth tables")
        arch, layouts = truth_labels(truth, items["video"], items["frame_id"])
        # the same anchors as the other modes (flips and relabellings included): a row's true layout is mirrored
        # and relabelled like its item, and a mirrored row's archetype is the mirror image of its frame's
        rows = anchor_layouts(layouts[source], kind, names, perms)
        row_arch = np.array([f"{a}|mirrored" if "flip" in k else str(a) for a, k in zip(arch[source], kind)])
        res = gt_neighbours(
            rows, row_arch, video, settings["k"], items=X, max_distance=None, shrink_k=settings["shrink_k"]
        )
    else:
        res = nn_descent(
            X,
            settings["k"],
            mode,
            n_iters=settings["n_iters"],
            delta=settings["delta"],
            similarity_threshold=settings["similarity_threshold"],
            alpha=settings["alpha"],
            max_distance=settings["max_distance"],
            groups=source,
            shrink_k=settings["shrink_k"],
            seed=seed,
            n_threads=n_threads,
        )
    stats = {k: v for k, v in res.stats.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    stats.update(
        items=int(len(X)),
        frames=int(len(items["x25d"])),
        k=int(res.k),
        neighbours_kept=float((res.neighbours >= 0).mean()),
    )
    rates = list(res.stats.get("update_rate", []))
    if truth:
        arch, _ = truth_labels(truth, items["video"], items["frame_id"])
        stats.update(grouping_stats(res.neighbours, arch[source], video))
    cols = {
        "item": np.arange(len(X)),
        "video": list(video),
        "frame_id": frame_id,
        "kind": list(kind),
        "source_item": source,
        "x25d": X.astype(np.float32),
        "neighbours": res.neighbours,
        "distances": np.where(np.isfinite(res.distances), res.distances, np.nan),
    }
    write_table(
        out_path,
        cols,
        SCHEMA,
        VERSION,
        {
            "category": category,
            "mode": mode,
            "k": int(res.k),
            "settings": settings,
            "update_rate": rates,
            "keypoint_names": list(names),
        },
    )
    log.info("%s: %s", category, stats)
    return {**stats, "update_rate": rates}, cols


def gallery(
    cols: dict, frames: Mapping, n_items: int = 4, n_neighbours: int = 5, tile: int = 128, seed: int = 0
) -> np.ndarray:
    """``(H, W, 3)`` RGB: rows of an item's frame and its nearest neighbours' frames (flipped items shown
    mirrored), labelled with video/frame and distance, so a person can check they show the same interaction.
    ``frames``: ``{video: frames table}``; a video without one is drawn as a blank tile."""

    cache: dict[str, object] = {}

    def image(i: int) -> np.ndarray:
        v = cols["video"][i]
        if v not in frames:  # a dataset without video files (the WildHOI release): a blank tile with its label
            return np.full((tile, tile, 3), 200, np.uint8)
        if v not in cache:
            cache[v] = read_frames(frames[v])
        fr = cache[v]
        row = int(np.flatnonzero(fr.frame_id == cols["frame_id"][i])[0])
        img = decode_jpeg(fr.jpeg[row])
        return img[:, ::-1] if "flip" in cols["kind"][i] else img

    rng = np.random.default_rng(seed)
    nb = cols["neighbours"]
    n_valid = (nb >= 0).sum(1)
    # items with the most neighbours first (random among equals); items without any only if nothing else
    order = np.lexsort((rng.random(len(nb)), -np.minimum(n_valid, n_neighbours)))
    chosen = order[:n_items]
    tiles, labels = [], []
    for i in chosen:
        row = [i] + [int(j) for j in nb[i, :n_neighbours] if j >= 0]
        row += [None] * (n_neighbours + 1 - len(row))
        for pos, j in enumerate(row):
            if j is None:
                tiles.append(np.full((tile, tile, 3), 255, np.uint8))
                labels.append("")
                continue
            tiles.append(image(j))
            dist = "" if pos == 0 else f" d={100 * cols['distances'][i, pos - 1]:.1f}cm"
            labels.append(f"{'item ' if pos == 0 else ''}{cols['video'][j]}:{cols['frame_id'][j]}{dist}")
    if not tiles:
        raise ValueError("the KNN table has no items to show")
    return contact_sheet(
        tiles,
        labels,
        n_neighbours + 1,
        tile_size=tile,
        title="KNN gallery: each row = an item (left) and its nearest neighbours",
    )


def write_gallery(path, cols: dict, frames: Mapping, **kw) -> None:

    write_png(path, gallery(cols, frames, **kw))
