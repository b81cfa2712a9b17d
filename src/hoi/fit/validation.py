"""Fits of held-out train videos: where a fit setting or a flow setting is chosen, never on a test video.

The default flow holds whole train videos out (``flow.validation_videos``, drawn by seed): it never trains on them,
and its validation curve (and, where set, its early stopping) reads only their NLL. :func:`validation_fit` fits
those videos' interaction frames with a method, exactly as the test frames are fitted
(:func:`hoi.fit.stage.category_fit`), and scores the object's translation against their truth
(``|t_pred - t_true|``, cm, the main table's measure). Every flow a method uses must have held out the same videos
(a variant trained on them would be scored on its own training data).

What the held-out videos still share with training: the KNN grouping and the mean occlusion maps are built from
all train videos, these included (the flows drop the held-out rows and their neighbours). A fit of them is
therefore a validation of the flow and the fit settings, not of the KNN or the contact maps.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence

import numpy as np

from hoi.fit.stage import category_fit
from hoi.flow.model import flow_metadata
from hoi.io import atomic_path, read_table
from hoi.tables import gather_rows
from hoi.tables import truth as truth_table
from hoi.tables.fits import SCHEMA as FIT_SCHEMA

__all__ = ["held_out_videos", "translation_errors_cm", "validation_fit", "validation_markdown"]


def held_out_videos(reference_flow, other_flows: Sequence = ()) -> list[str]:
    """The train videos ``reference_flow`` (the default flow file) held out, checked against every flow in
    ``other_flows`` (a method's variant flow): ValueError naming the file when one held out other videos or none."""
    held = list(flow_metadata(reference_flow).get("validation_videos") or [])
    if not held:
        raise ValueError(
            f"{reference_flow}: the flow held no train video out (flow.validation_videos is 0, or the category "
            "has too few train videos), so there is nothing to validate on"
        )
    for path in other_flows:
        other = list(flow_metadata(path).get("validation_videos") or [])
        if sorted(other) != sorted(held):
            raise ValueError(
                f"{path}: held out train videos {other}, the default flow {reference_flow} held out {held}; a fit "
                "of these videos with it would score it on its own training data"
            )
    return sorted(held)


def translation_errors_cm(fit_path, truth: Mapping[str, str | os.PathLike]) -> tuple[list, np.ndarray]:
    """The frames ``[(video, frame_id)]`` of a fit table and their object translation errors ``(B,)`` in cm,
    ``100 |t_pred - t_true|`` (body frame), against the truth tables ``{video: path}``."""
    fit, _ = read_table(fit_path, FIT_SCHEMA, columns=["video", "frame_id", "obj_t"])
    video = [str(v) for v in fit["video"]]
    frame_id = [int(f) for f in fit["frame_id"]]
    t_true = np.asarray(gather_rows(truth, truth_table.SCHEMA, video, frame_id, ["obj_t"])["obj_t"], np.float64)
    t_pred = np.stack([np.asarray(t, np.float64) for t in fit["obj_t"]])
    return list(zip(video, frame_id)), 100.0 * np.linalg.norm(t_pred - t_true, axis=-1)


def validation_fit(
    category: str,
    method: str,
    settings: dict,
    annotation_dir,
    detections: Mapping[str, str | os.PathLike],
    truth: Mapping[str, str | os.PathLike],
    reference_flow,
    out_table,
    out_json,
    body,
    frames: Mapping[str, str | os.PathLike] | None = None,
    flow_path=None,
    mean_path=None,
    seed: int = 0,
) -> dict:
    """Fit the held-out train videos of a category with one method; write the fit table and ``out_json``.

    Args:
        settings: the method's fit settings (as for :func:`hoi.fit.stage.category_fit`).
        annotation_dir: the train split's annotation folder (``{video}.parquet`` per train video).
        detections, truth, frames: ``{video: table}`` of the train videos (only the held-out ones are read).
        reference_flow: the default flow (``flow/{category}.pt``), whose metadata names the held-out videos.
        flow_path: the method's own flow (methods with the prior); mean_path: the mean occlusion maps (contact).
    Returns (and writes): ``{"category", "method", "videos", "frames", "translation_cm_mean",
    "translation_cm": [per frame], "keys": [[video, frame_id]], "settings"}``.
    """
    held = held_out_videos(reference_flow, [flow_path] if flow_path is not None else [])
    missing = [v for v in held if v not in detections or v not in truth]
    if missing:
        raise ValueError(f"{category}/{method}: held-out videos {missing} have no detections or truth table given")
    summary = category_fit(
        category,
        method,
        settings,
        [os.path.join(os.fspath(annotation_dir), f"{v}.parquet") for v in held],
        {v: detections[v] for v in held},
        out_table,
        body,
        frames={v: frames[v] for v in held} if frames else None,
        flow_path=flow_path,
        mean_path=mean_path,
        seed=seed,
        truth={v: truth[v] for v in held},
    )
    keys, err = translation_errors_cm(out_table, truth)
    record = {
        "category": category,
        "method": method,
        "videos": held,
        "frames": len(keys),
        "frames_skipped": summary["frames_skipped"],
        "translation_cm_mean": float(err.mean()),
        "translation_cm": err.tolist(),
        "keys": [[v, f] for v, f in keys],
        "settings": settings,
    }
    with atomic_path(out_json) as tmp:
        with open(tmp, "w") as f:
            json.dump(record, f, indent=1)
    return record


def validation_markdown(records: Sequence[dict]) -> str:
    """``metrics/validation_fits.md``: object translation (cm) of each method on each category's held-out train
    videos, the mean over categories, and the frames fitted."""
    if not records:
        raise ValueError("validation_markdown: no validation records")
    methods = list(dict.fromkeys(r["method"] for r in records))
    cats = sorted({r["category"] for r in records})
    by = {(r["method"], r["category"]): r for r in records}
    lines = [
        "# Fits of held-out train videos (validation: no test video is read)",
        "",
        "Object translation (cm), mean over each category's interaction frames of the train videos the default "
        "flow held out. Settings are chosen here, never on the test table. The KNN grouping and the mean occlusion "
        "maps were built with these videos among the train videos (`hoi.fit.validation`).",
        "",
        "| method | " + " | ".join(cats) + " | mean |",
        "|---|" + "---|" * (len(cats) + 1),
    ]
    for m in methods:
        vals = [by[(m, c)]["translation_cm_mean"] if (m, c) in by else None for c in cats]
        have = [v for v in vals if v is not None]
        mean = f"{sum(have) / len(have):.2f}" if len(have) == len(cats) else "–"
        lines.append(f"| {m} | " + " | ".join("–" if v is None else f"{v:.2f}" for v in vals) + f" | {mean} |")
    frames = {c: sorted({by[(m, c)]["frames"] for m in methods if (m, c) in by}) for c in cats}
    lines += ["", "Frames fitted: " + ", ".join(f"{c} {'/'.join(map(str, n))}" for c, n in frames.items()) + "."]
    return "\n".join(lines) + "\n"
