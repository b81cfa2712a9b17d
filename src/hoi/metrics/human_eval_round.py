"""The human evaluation's rounds (the paper's supplementary "Human Evaluation on WildHOI-test"): per category, the
two methods' reconstructions of every test frame both fitted, drawn as images and written as a round of blind
pairwise Label Studio tasks with its private key (the formats: :mod:`hoi.review.pairwise`).

- Each frame gets one image per method (:func:`hoi.viz.views.reconstruction_image`): the frame with the
  reconstruction drawn over it, and the reconstruction alone from the configured views, with cameras placed from
  the two fitted bodies and shared by both methods (:func:`hoi.viz.views.shared_cameras`). The round reads the
  fit tables, the frames and the body model, never truth: it works on videos without any.
- Which method is on the left is drawn per frame, ``hoi.seeding.rng(seed, "human_eval", category, "order",
  video, frame_id)``; the images' names (``.., "names")``), the tasks' keys (``.., "keys")``), the tasks' order
  (``.., "tasks")``) and, with ``max_frames``, the frames (``.., "frames")``) are drawn from the same seed.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hoi.io.atomic import atomic_path, write_json
from hoi.review.pairwise import KEY_VERSION, LEFT, PROJECT, RIGHT, pairwise_label_config
from hoi.seeding import rng as make_rng

__all__ = ["write_eval_round"]


def _hex_names(rng: np.random.Generator, n: int, digits: int) -> list[str]:
    """``n`` distinct random lowercase hex strings of ``digits`` digits."""
    names: list[str] = []
    seen: set[str] = set()
    while len(names) < n:
        name = "".join(f"{b:02x}" for b in rng.integers(0, 256, size=(digits + 1) // 2))[:digits]
        if name not in seen:
            seen.add(name)
            names.append(name)
    return names


def _common_frames(fits: Mapping[str, dict], paths: Mapping[str, Any]) -> list[tuple[str, int]]:
    """The (video, frame_id) both methods fitted, sorted."""
    keys = []
    for m, fit in fits.items():
        frame_keys = list(zip(map(str, fit["video"]), map(int, fit["frame_id"])))
        if len(set(frame_keys)) != len(frame_keys):
            raise ValueError(f"{paths[m]}: a frame appears twice")
        keys.append(set(frame_keys))
    common = sorted(set.intersection(*keys))
    if not common:
        raise ValueError(f"{' and '.join(map(str, paths.values()))}: no frame fitted by both methods")
    return common


def _frame_scenes(rows: Mapping[str, tuple[dict, int]], body, template) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{method: (body vertices, object vertices)}`` in the image camera's frame, for ``rows`` ``{method: (fit
    table, row)}`` of one frame (the fit's body through the body model, its object through the template)."""
    import torch

    from hoi.viz.views import to_camera

    from .evaluate import object_vertices

    with torch.no_grad():
        posed = body(
            torch.as_tensor(np.stack([t["betas"][k] for t, k in rows.values()]), dtype=body.dtype),
            torch.as_tensor(np.stack([t["body_pose"][k] for t, k in rows.values()]), dtype=body.dtype),
        )
    vertices = posed.vertices.double().numpy()
    scene = {}
    for j, (m, (t, k)) in enumerate(rows.items()):
        obj = object_vertices(
            template, t["obj_R"][k], t["obj_t"][k], float(t["obj_scale"][k]), t["obj_articulation"][k]
        )
        place = t["cam_R"][k], t["cam_T"][k]
        scene[m] = (to_camera(vertices[j], *place), to_camera(obj, *place))
    return scene


def write_eval_round(
    category: str,
    fits: Mapping[str, str | os.PathLike],
    frames: Mapping[str, str | os.PathLike],
    body,
    out_dir: str | os.PathLike,
    key_path: str | os.PathLike,
    document_root: str | os.PathLike,
    settings: Mapping[str, Any],
) -> dict:
    """Write a category's round (module docstring) to ``out_dir`` and its key to ``key_path``.

    Args:
        fits: ``{method: fit table}`` of method A and method B, in that order (``fit/{method}/{category}.parquet``).
        frames: ``{video: frames table}`` of the test videos.
        body: the run's body model (:func:`hoi.body.build_body_model`).
        document_root: the folder Label Studio serves local files from; the images' URLs are relative to it.
        settings: :attr:`hoi.review.pairwise.EvalPlan.settings`, and optionally ``exclude_videos``: videos whose
            frames the round leaves out (the unseen-interaction probe's, scored apart from every headline).

    Returns:
        counts for the log: frames, and frames with method A on the left.
    """
    from hoi.objects import load_template
    from hoi.review.rounds import save_jpeg, served_url
    from hoi.tables.fits import read_fit_table
    from hoi.tables.frames import FrameImages
    from hoi.viz.views import reconstruction_image, shared_cameras

    methods = list(settings["methods"])
    if list(fits) != methods:
        raise ValueError(f"fit tables of {list(fits)}, but the round compares {methods}")
    seed, views, size = int(settings["seed"]), list(settings["views"]), int(settings["size"])
    tables = {m: read_fit_table(p)[0] for m, p in fits.items()}
    frame_keys = _common_frames(tables, fits)
    if excluded := set(map(str, settings.get("exclude_videos") or ())):
        frame_keys = [k for k in frame_keys if k[0] not in excluded]
        if not frame_keys:
            raise ValueError(
                f"{category}: every frame both methods fitted is of a video left out ({sorted(excluded)[:3]})"
            )
    if settings.get("max_frames") and len(frame_keys) > int(settings["max_frames"]):
        pick = make_rng(seed, "human_eval", category, "frames").choice(
            len(frame_keys), int(settings["max_frames"]), False
        )
        frame_keys = [frame_keys[i] for i in sorted(pick)]
    row = {
        m: {k: i for i, k in enumerate(zip(map(str, t["video"]), map(int, t["frame_id"])))} for m, t in tables.items()
    }
    template = load_template(category)
    out, root = Path(out_dir), Path(document_root).resolve()
    (out / "images").mkdir(parents=True, exist_ok=True)
    names = _hex_names(make_rng(seed, "human_eval", category, "names"), 2 * len(frame_keys), 16)
    keys = _hex_names(make_rng(seed, "human_eval", category, "keys"), len(frame_keys), 12)
    reader, body_faces = FrameImages({str(v): p for v, p in frames.items()}), body.faces.numpy()
    tasks, key_tasks = [], []
    for n, (video, fid) in enumerate(frame_keys):
        image = reader.image(video, fid, str(fits[methods[0]]))
        i = {m: row[m][(video, fid)] for m in methods}
        scene = _frame_scenes({m: (tables[m], i[m]) for m in methods}, body, template)
        cam_R = [tables[m]["cam_R"][i[m]] for m in methods]
        cameras = shared_cameras(cam_R, [scene[m][0] for m in methods], [scene[m][1] for m in methods], views, size)
        a_left = bool(make_rng(seed, "human_eval", category, "order", video, fid).random() < 0.5)
        order = methods if a_left else methods[::-1]
        files = {}
        for side, m in zip((LEFT, RIGHT), order):
            body_cam, obj_cam = scene[m]
            K = tables[m]["K"][i[m]]
            drawn = reconstruction_image(image, body_cam, body_faces, obj_cam, template.faces, K, cameras, size)
            path = out / "images" / f"{names[2 * n + (0 if side == LEFT else 1)]}.jpg"
            save_jpeg(path, drawn)
            files[side] = path
        key = f"t{keys[n]}"
        tasks.append({"data": {"key": key, LEFT: served_url(files[LEFT], root), RIGHT: served_url(files[RIGHT], root)}})
        key_tasks.append(
            {
                "key": key,
                "video": video,
                "frame_id": fid,
                LEFT: order[0],
                RIGHT: order[1],
                "images": {s: files[s].name for s in (LEFT, RIGHT)},
            }
        )
    shuffled = make_rng(seed, "human_eval", category, "tasks").permutation(len(tasks))
    with atomic_path(out / "tasks.json") as tmp:
        tmp.write_text(json.dumps([tasks[i] for i in shuffled], indent=1) + "\n", encoding="utf-8")
    with atomic_path(out / "tasks.xml") as tmp:
        tmp.write_text(pairwise_label_config(), encoding="utf-8")
    write_json(out / "project.json", {**PROJECT, "maximum_annotations": int(settings["overlap"])})
    key_record = {"version": KEY_VERSION, "category": category, "methods": methods, "seed": seed, "views": views}
    write_json(key_path, {**key_record, "tasks": key_tasks})
    return {"frames": len(tasks), "A_left": sum(k[LEFT] == methods[0] for k in key_tasks)}
