"""Annotate every video of one category (filter, body refit, object pose from clicks, 2D HOI keypoints, 2.5D) and
compute each video's occlusion maps from the fitted meshes."""

from hoi.annotate.stage import VideoFiles, annotate_category_files
from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, i, o = snakemake.params, snakemake.input, snakemake.output
truth = list(i.truth) or [None] * len(p.videos)  # the truth tables where the dataset has them (3D joint errors)
videos = [
    VideoFiles(*files)
    for files in zip(p.videos, p.splits, i.frames, i.detections, o.annotations, o.occlusion, truth, strict=True)
]
with (
    job_logging(snakemake.log[0]),
    recorded_run(
        snakemake.output.tracking, EXPERIMENT, "annotate", {"annotate": p.settings, "body": p.body}, category=p.category
    ) as run,
):
    body = build_body_model(
        p.body["kind"], getattr(snakemake.input, "body_model", None), snakemake.config["body"]["cache_dir"]
    )
    summaries = annotate_category_files(
        p.category,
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
