"""Fit one category's test frames with one method (body, object pose and scale; prior, contact or PHOSA)."""

from hoi.body import job_body_model
from hoi.fit import category_fit
from hoi.joblog import job_logging
from hoi.tables import by_video, video_tables
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
with (
    job_logging(snakemake.log[0]) as log,
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "fit",
        {"fit": p.settings, "body": p.body, "seed": p.seed},
        category=wc.category,
        method=wc.method,
    ) as run,
):
    import torch

    torch.set_num_threads(snakemake.threads)
    body = job_body_model(snakemake)
    summary = category_fit(
        wc.category,
        wc.method,
        p.settings,
        list(video_tables(i.annotations, p.videos).values()),
        by_video(p.videos, i.detections),
        o.table,
        body,
        frames=by_video(p.videos, getattr(i, "frames", [])),
        flow_path=getattr(i, "flow", None),
        mean_path=getattr(i, "mean", None),
        seed=p.seed,
        truth=by_video(p.videos, getattr(i, "truth", [])),
        progress=lambda r: run.log_metrics({k: v for k, v in r.items() if k != "step"}, step=r["step"]),
    )
    run.log_metrics(summary)
