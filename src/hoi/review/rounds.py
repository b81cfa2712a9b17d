"""The loop's rounds in Label Studio: a round's tasks (:data:`hoi.tables.loop.TASKS`) written as a Label Studio
import (the frames, the model's pose drawn over each, its clicks as predictions, its score for "Uncertainty
sampling"), and a Label Studio export read back as the round's answers (:data:`hoi.tables.loop.ANSWERS`).

Images are written next to the tasks, under ``images/``, and named in the tasks as Label Studio's local-files
URLs, ``/data/local-files/?d=<path under the document root>``: start Label Studio with
``LABEL_STUDIO_LOCAL_FILES_SERVING_ENABLED=true`` and ``LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT`` at the run's
results folder, and add a local-files storage of a folder above the round's (docs/loop.md).

What a person is asked to click follows the run's click protocol (:mod:`hoi.objpose.protocol`, config ``clicks``):
with ``keypoints``, every task shows the category's keypoint sheet (:func:`hoi.objpose.protocol.keypoint_sheet`,
written once a round as ``images/keypoints.png``) below the frame, and the header asks for each visible keypoint
of it, labelled with its part; with ``outline`` (and for a ball in either protocol,
:meth:`~hoi.objpose.protocol.ClickProtocol.for_template`), no sheet, and the header asks for points on each
visible part's outline.

An answer per task (:func:`answers_from_export`):

- a **click** task (round 0, the test frames): the annotation's clicks; skipped (cancelled): no clicks, the frame
  stays unlabelled;
- a **review** task: the verdict; with ``wrong`` the annotation's clicks are the correction (the clicks the person
  left after moving, deleting and adding the model's); with ``correct`` none (the model's pose is accepted); a
  skipped review counts as ``wrong`` with no correction (a person could not confirm the pose).

A task with no annotation is an error that names the export and the frames still to do: the round is not
finished.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from hoi.objects import load_template
from hoi.objpose.outline import edge_pixels
from hoi.objpose.predict import render_labels
from hoi.objpose.protocol import ClickProtocol, keypoint_sheet
from hoi.review.tasks import ReviewItem, read_export, write_round
from hoi.tables import loop as lt
from hoi.tables.frames import FrameImages

#: a part's colour in the overlay (RGB), by part index
PART_COLOURS = np.array(
    [[230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48], [145, 30, 180], [70, 240, 240]],
    np.float64,
)
#: the round's keypoint sheet, under its ``images/`` (a frame's image is ``{video}_{frame:06d}.jpg``)
KEYPOINT_SHEET = "keypoints.png"


def draw_pose(image: np.ndarray, labels: np.ndarray, alpha: float = 0.45) -> np.ndarray:
    """The frame ``(H, W, 3)`` uint8 with a pose's part label map ``(H, W)`` (``-1`` off the object) drawn over it:
    each part tinted in its colour, its outline in full colour."""
    out = np.asarray(image, np.float64).copy()
    for p in np.unique(labels[labels >= 0]):
        region = labels == p
        colour = PART_COLOURS[int(p) % len(PART_COLOURS)]
        out[region] = (1 - alpha) * out[region] + alpha * colour
        out[edge_pixels(region)] = colour
    return np.clip(out, 0, 255).astype(np.uint8)


def save_jpeg(path: Path, rgb: np.ndarray) -> None:
    """Write an ``(H, W, 3)`` RGB image as a JPEG with no metadata (what a voter or reviewer is shown)."""
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92]):
        raise OSError(f"{path}: could not write the image")


def save_png(path: Path, rgb: np.ndarray) -> None:
    """Write an ``(H, W, 3)`` RGB image as a PNG (a drawing: its thin lines and text stay sharp)."""
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"{path}: could not write the image")


def write_labelstudio_round(
    category: str,
    tasks_path: str | os.PathLike,
    frames: dict[str, str],
    out_dir: str | os.PathLike,
    document_root: str | os.PathLike,
    protocol: ClickProtocol | None = None,
) -> Path:
    """Write a round's tasks as a Label Studio import under ``out_dir``: ``tasks.json`` (one task per frame, key
    ``"video/frame_id"``), its label config ``tasks.xml`` and the images. ``frames``: ``{video: frames table}``;
    ``document_root``: the folder Label Studio serves local files from (the images' URLs are relative to it);
    ``protocol``: what the person clicks (the config's ``clicks``, :meth:`ClickProtocol.from_settings`; None: the
    outline protocol, what rounds asked for before). With the ``keypoints`` protocol (after
    :meth:`ClickProtocol.for_template`: a ball is clicked on its outline), the category's keypoint sheet
    ``(360, 1080, 3)`` is written to ``images/keypoints.png`` and every task's ``data.reference`` names it
    (module docstring). Returns the tasks file."""
    if protocol is not None and not isinstance(protocol, ClickProtocol):
        raise TypeError(f"protocol must be a ClickProtocol or None, got {type(protocol).__name__}")
    tasks, meta = lt.read(tasks_path, lt.TASKS)
    template = load_template(category)
    protocol = (protocol or ClickProtocol.from_settings(None)).for_template(template)
    out = Path(out_dir)
    (out / "images").mkdir(parents=True, exist_ok=True)
    root = Path(document_root).resolve()
    reference = ""
    if protocol.kind == "keypoints":
        sheet = out / "images" / KEYPOINT_SHEET
        save_png(sheet, keypoint_sheet(template, protocol.per_part))
        reference = served_url(sheet, root)
    review = any(k == "review" for k in tasks["kind"])
    items, reader = [], FrameImages(frames)
    for i, (v, f, kind) in enumerate(zip(tasks["video"], tasks["frame_id"], tasks["kind"])):
        img = reader.image(str(v), int(f), str(tasks_path))
        H, W = img.shape[:2]
        image = out / "images" / f"{v}_{int(f):06d}.jpg"
        save_jpeg(image, img)
        overlay = ""
        if kind == "review":
            R, t, K = tasks["R"][i], tasks["t"][i], tasks["K"][i]
            drawn = draw_pose(img, render_labels(template, R, t, K, W, H)) if np.isfinite(R).all() else img
            path = out / "images" / f"{v}_{int(f):06d}.pose.jpg"
            save_jpeg(path, drawn)
            overlay = served_url(path, root)
        score = float(tasks["score"][i]) if np.isfinite(tasks["score"][i]) else 0.0
        items.append(
            ReviewItem(
                key=f"{v}/{int(f)}",
                image=served_url(image, root),
                overlay=overlay,
                width=W,
                height=H,
                clicks=np.asarray(tasks["clicks"][i]),
                score=min(max(score, 0.0), 1.0),
                model_version=f"{category}-r{int(meta.get('round', 0))}",
            )
        )
    write_round(out / "tasks.json", items, template.part_names, verdict=review, reference=reference)
    return out / "tasks.json"


def served_url(path: Path, root: Path) -> str:
    """The URL Label Studio serves a file under its document root ``root`` at (local-files storage)."""
    try:
        rel = path.resolve().relative_to(root)
    except ValueError:
        raise ValueError(f"{path} is not under Label Studio's document root {root}") from None
    return f"/data/local-files/?d={rel.as_posix()}"


def answers_from_export(
    category: str, export: str | os.PathLike | list, tasks_path: str | os.PathLike, out: str | os.PathLike
) -> dict:
    """A round's answers table (:data:`hoi.tables.loop.ANSWERS`) from a Label Studio JSON export of its tasks
    (module docstring). Returns counts for the log.

    Raises:
        ValueError, naming the export: a task of the round that no one has annotated, or an answer for a frame
        that is not a task of the round.
    """
    template = load_template(category)
    tasks, meta = lt.read(tasks_path, lt.TASKS)
    keys = [f"{v}/{int(f)}" for v, f in zip(tasks["video"], tasks["frame_id"])]
    answers = {a.key: a for a in read_export(export, template.part_names)}
    where = export if isinstance(export, (str, os.PathLike)) else "the export"
    extra = sorted(set(answers) - set(keys))
    if extra:
        raise ValueError(f"{where}: answers for frames that are not tasks of this round: {extra[:5]}")
    missing = [k for k in keys if k not in answers]
    if missing:
        raise ValueError(
            f"{where}: {len(missing)} of the round's {len(keys)} tasks are not annotated yet: {missing[:5]}"
        )
    n = len(keys)
    m = tasks["clicks"].shape[1] if n else 0
    clicks = np.full((n, m, 3), np.nan)
    clicks[:, :, 2] = -1
    verdicts = [""] * n
    for i, (k, kind) in enumerate(zip(keys, tasks["kind"])):
        a = answers[k]
        if kind == "review":
            verdicts[i] = "wrong" if a.cancelled else a.verdict
            if not verdicts[i]:
                raise ValueError(f"{where}: frame {k}: a review without a verdict")
        take = (kind == "click" or verdicts[i] == "wrong") and not a.cancelled
        if take and len(a.clicks):
            c = np.asarray(a.clicks, float)[:m]
            clicks[i, : len(c)] = c
    cols = {
        "video": list(tasks["video"]),
        "frame_id": np.asarray(tasks["frame_id"], np.int64),
        "kind": list(tasks["kind"]),
        "verdict": verdicts,
        "clicks": clicks,
        "annotator": [str(answers[k].annotator) for k in keys],
    }
    lt.write(
        out, cols, lt.ANSWERS, {"category": category, "round": int(meta.get("round", 0)), "annotator": "labelstudio"}
    )
    return {"tasks": n, "wrong": verdicts.count("wrong"), "correct": verdicts.count("correct")}
