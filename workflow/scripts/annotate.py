"""Annotate every video of one category (filter, body refit, object pose from clicks, 2D HOI keypoints, 2.5D) and
compute each video's occlusion maps from the fitted meshes, into one folder per split."""

import os

from hoi.annotate.stage import VideoFiles, annotate_category_files
from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.tables import video_tables
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, i, o, category = snakemake.params, snakemake.input, snakemake.output, snakemake.wildcards.category
truth = list(getattr(i, "truth", [])) or [None] * len(p.videos)  # where the dataset has it (3D joint errors)
annotations = {split: video_tables(o[split], p.videos) for split in ("train", "test")}
occlusion = {split: video_tables(o[f"occlusion_{split}"], p.videos) for split in ("train", "test")}
for folder in (o.train, o.test, o.occlusion_train, o.occlusion_test):
    os.makedirs(folder, exist_ok=True)  # a split without videos is an empty folder
videos = [
    VideoFiles(v, s, frames, det, annotations[s][v], occlusion[s][v], t)
    for v, s, frames, det, t in zip(p.videos, p.splits, i.frames, i.detections, truth, strict=True)
]
with (
    job_logging(snakemake.log[0]),
    recorded_run(
        o.tracking, EXPERIMENT, "annotate", {"annotate": p.settings, "body": p.body}, category=category
    ) as run,
):
    body = job_body_model(snakemake)
    summaries = annotate_category_files(
        category,
        videos,
        p.settings,
        body,
        progress=lambda video, s: run.log_metrics({f"{video}.{k}": v for k, v in s.items()}),
    )
    run.log_metrics(
        {
            k: sum(s[k] for s in summaries.values()) / len(summaries)
            for k in set.intersection(*(set(s) for s in summaries.values()))
        }
    )
