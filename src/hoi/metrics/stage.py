"""The metrics stage of the DAG: ``metrics/{method}/{category}.json`` (the record the summary tables read), the
per-frame errors ``metrics/{method}/{category}.frames.csv``, the qualitative figure ``.png``, and the initial
estimate's errors ``metrics/init/{category}.json`` (shared by every method, scored once).

Each frame is flagged ``unseen_interaction`` (a column of the frames.csv) where its true archetype is one no train
video shows (the unseen-interaction probe's frames, :func:`hoi.tables.truth.unseen_interaction`). The records'
headline means (``metrics``, ``init_metrics``) and ``frames`` are over the other frames only; where any frame is
unseen the record adds ``frames_unseen`` and the means over those frames (``unseen_metrics``,
``unseen_init_metrics``). Without unseen frames the records are as before the probe existed."""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np
import pandas as pd

from hoi.io import write_json
from hoi.io.atomic import atomic_path
from hoi.metrics.evaluate import METRIC_KEYS, TRUTH_COLUMNS, evaluate_fit, object_vertices
from hoi.metrics.per_frame import UNSEEN
from hoi.objects import load_template
from hoi.settings.fit import SETTING_KEYS
from hoi.tables import read_concat
from hoi.tables import truth as truth_table
from hoi.tables.fits import read_fit_table, skipped_counts
from hoi.tables.frames import decode_jpeg, read_frames
from hoi.tables.truth import unseen_archetypes, unseen_interaction
from hoi.viz.qualitative import write_qualitative_figure

log = logging.getLogger(__name__)

N_QUALITATIVE = 3


def flag_unseen(rows: pd.DataFrame, truth: Mapping) -> pd.DataFrame:
    """``rows`` (per-frame errors with ``video, frame_id``) with the :data:`UNSEEN` column from the truth tables
    ``{video: path}``."""
    return rows.assign(**{UNSEEN: unseen_interaction(truth, rows["video"].astype(str), rows["frame_id"])})


def split_means(rows: pd.DataFrame, prefix: str = "") -> tuple[dict, dict | None]:
    """The per-frame errors' means ``{key: mean}`` (the :data:`METRIC_KEYS`, columns ``prefix + key``) over the
    seen frames and over the unseen ones (None where no frame is unseen); ValueError when every frame is unseen
    (the headline would have no frame)."""
    unseen = rows[UNSEEN].to_numpy(bool) if UNSEEN in rows else np.zeros(len(rows), bool)
    if unseen.all():
        raise ValueError(
            f"all {len(rows)} scored frames show an unseen interaction: no ordinary test frame for the headline "
            "(the interaction filter kept none of the ordinary test videos' frames; give the world more test videos)"
        )
    means = lambda sel: {k: float(rows.loc[sel, prefix + k].mean()) for k in METRIC_KEYS}  # noqa: E731
    return means(~unseen), (means(unseen) if unseen.any() else None)


def table_frame(columns: dict) -> pd.DataFrame:
    """A ``read_table`` dict as a DataFrame (array columns as one array per cell)."""
    return pd.DataFrame({k: (list(v) if isinstance(v, np.ndarray) and v.ndim > 1 else v) for k, v in columns.items()})


def _qualitative(path, fit: dict, truth: dict, rows: pd.DataFrame, body, template, frames: Mapping, title: str) -> None:
    """The paper's qualitative figure for a few test frames (spread over the fitted frames)."""
    import torch

    pick = np.unique(np.linspace(0, len(fit["video"]) - 1, min(N_QUALITATIVE, len(fit["video"]))).round().astype(int))
    pos = {(v, int(f)): i for i, (v, f) in enumerate(zip(truth["video"], truth["frame_id"]))}
    panels, cache = [], {}
    for i in pick:
        video, fid = fit["video"][i], int(fit["frame_id"][i])
        j = pos[(video, fid)]
        if video not in cache:
            cache[video] = read_frames(frames[video])
        fr = cache[video]
        image = decode_jpeg(fr.jpeg[int(np.flatnonzero(fr.frame_id == fid)[0])])
        with torch.no_grad():
            vb = (
                body(
                    torch.as_tensor(np.stack([fit["betas"][i], truth["betas"][j]]), dtype=body.dtype),
                    torch.as_tensor(np.stack([fit["body_pose"][i], truth["body_pose"][j]]), dtype=body.dtype),
                )
                .vertices.double()
                .numpy()
            )
        fo = object_vertices(
            template, fit["obj_R"][i], fit["obj_t"][i], float(fit["obj_scale"][i]), fit["obj_articulation"][i]
        )
        to = object_vertices(
            template, truth["obj_R"][j], truth["obj_t"][j], float(truth["obj_scale"][j]), truth["obj_articulation"][j]
        )
        err = float(rows["translation_cm"].iloc[i])
        panels.append(
            (
                image,
                {"body": vb[0], "object": fo, "cam_R": fit["cam_R"][i], "cam_T": fit["cam_T"][i], "K": fit["K"][i]},
                {"body": vb[1], "object": to},
                f"{video}:{fid} {err:.0f}cm",
            )
        )
    write_qualitative_figure(path, panels, body.faces.numpy(), template.faces, title)


def category_metrics(
    category: str,
    method: str,
    fit_path,
    truth: Mapping,
    out_json,
    out_csv,
    out_png,
    body,
    settings: dict,
    frames: Mapping | None = None,
    seed: int = 0,
    n_samples: int = 10000,
    init_path=None,
) -> dict:
    """Evaluate one method's fits of one category against the truth; write the record, the CSV and the figure.

    Args:
        truth: ``{video: truth table}`` of the test videos; frames: ``{video: frames table}`` (for the figure).
        settings: the method's settings as the tables select rows by them: ``lambda_prior``, ``lambda_contact``,
            ``interaction``, ``virtual_cameras``, ``flow_supervision`` (and, in the data-scale ablation,
            ``train_videos``).
        init_path: the category's :func:`init_metrics` record (the initial estimate is shared by every method
            and scored once); None scores it here.
    Returns:
        the record (also written to ``out_json``).
    """

    fit, meta = read_fit_table(fit_path)
    truth_paths = truth
    truth = read_concat(truth, truth_table.SCHEMA, truth_table.VERSION, columns=list(TRUTH_COLUMNS))
    template = load_template(category)
    init = None
    if init_path is not None:
        init = read_json_record(init_path, ("category", "frames", "init_metrics"))
        n_init = init["frames"] + init.get("frames_unseen", 0)
        if init["category"] != category or n_init != len(fit["video"]):
            raise ValueError(
                f"{init_path}: scores {n_init} {init['category']} frames, but {fit_path} "
                f"holds {len(fit['video'])} {category} frames (rerun the init metrics)"
            )
    rows, _ = evaluate_fit(
        table_frame(fit),
        table_frame(truth),
        body,
        template,
        seed=seed,
        n_samples=n_samples,
        estimates=("final",) if init is not None else ("final", "init"),
    )
    rows = flag_unseen(rows, truth_paths)
    seen_means, unseen_means = split_means(rows)
    n_unseen = int(rows[UNSEEN].sum())
    if init is not None:
        init_means, unseen_init = init["init_metrics"], init.get("unseen_init_metrics")
    else:
        init_means, unseen_init = split_means(rows, "init_")
    record = {
        "method": method,
        "category": category,
        "frames": len(rows) - n_unseen,
        "settings": {
            **{k: settings[k] for k in SETTING_KEYS},
            **({"train_videos": settings["train_videos"]} if "train_videos" in settings else {}),
        },
        "metrics": seen_means,
        "init_metrics": init_means,
        # the unseen-interaction probe's frames, apart from the headline (only where there are some)
        **(
            {
                "frames_unseen": n_unseen,
                "unseen_archetypes": unseen_archetypes(truth_paths),
                "unseen_metrics": unseen_means,
                "unseen_init_metrics": unseen_init,
            }
            if n_unseen
            else {}
        ),
        "fit_seconds_per_frame": meta.get("seconds_per_frame"),
        "frames_skipped": skipped_counts(meta.get("skipped", [])),  # {reason: frames}, not fitted nor scored
        "frame_selection": meta.get("frame_selection", "interaction frames"),
        # PHOSA without its fine term for this object (a scanned template without part pairs), for the tables' notes
        **({"phosa_fine_skipped": meta["phosa_fine_skipped"]} if meta.get("phosa_fine_skipped") else {}),
    }
    write_json(out_json, record)
    with atomic_path(out_csv) as tmp:
        rows.to_csv(tmp, index=False)
    if out_png is not None:
        _qualitative(
            out_png,
            fit,
            truth,
            rows,
            body,
            template,
            frames,
            f"{category} / {method}: input, fit overlaid, side and top views (fit vs truth)",
        )
    log.info("%s/%s: %s", category, method, {k: round(v, 2) for k, v in record["metrics"].items()})
    if n_unseen:
        log.info(
            "%s/%s, %d unseen-interaction frames: %s",
            category,
            method,
            n_unseen,
            {k: round(v, 2) for k, v in record["unseen_metrics"].items()},
        )
    return record


def init_metrics(
    category: str,
    initial_path,
    truth: Mapping,
    out_json,
    body,
    seed: int = 0,
    n_samples: int = 10000,
) -> dict:
    """Score the initial estimate of a category's test frames once (the detectors' body and object estimates, the
    fit stage's ``fit/{category}.initial.parquet``, :func:`hoi.fit.stage.write_initial_estimate`):
    ``metrics/init/{category}.json`` with ``category, frames, init_metrics, frames_skipped``."""

    template = load_template(category)
    fit, meta = read_fit_table(initial_path)
    truth_paths = truth
    truth = read_concat(truth, truth_table.SCHEMA, truth_table.VERSION, columns=list(TRUTH_COLUMNS))
    rows, _ = evaluate_fit(
        table_frame(fit), table_frame(truth), body, template, seed=seed, n_samples=n_samples, estimates=("init",)
    )
    rows = flag_unseen(rows, truth_paths)
    seen_means, unseen_means = split_means(rows, "init_")
    n_unseen = int(rows[UNSEEN].sum())
    record = {
        "category": category,
        "frames": len(rows) - n_unseen,
        "init_metrics": seen_means,
        "frames_skipped": skipped_counts(meta.get("skipped", [])),
        **({"frames_unseen": n_unseen, "unseen_init_metrics": unseen_means} if n_unseen else {}),
    }
    write_json(out_json, record)
    log.info("%s/init: %s", category, {k: round(v, 2) for k, v in record["init_metrics"].items()})
    return record


def read_json_record(path, keys) -> dict:
    """A JSON record with the given keys; a clear error naming the file otherwise."""
    import json

    try:
        with open(path) as f:
            rec = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable JSON record ({e})") from None
    missing = [k for k in keys if k not in rec]
    if missing:
        raise ValueError(f"{path}: missing keys {missing}")
    return rec
