"""Mean occlusion maps of a category (train videos) and their heat-map figure."""

from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.occlusion.jobs import category_mean_occlusion
from hoi.tables import video_tables
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc, out = snakemake.params, snakemake.wildcards, snakemake.output
with (
    job_logging(snakemake.log[0]),
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "mean_occlusion",
        {"body": p.body, "videos": len(p.videos)},
        category=wc.category,
    ) as run,
):
    body = job_body_model(snakemake)
    run.log_metrics(
        category_mean_occlusion(
            wc.category, list(video_tables(snakemake.input.occlusion, p.videos).values()), out.npz, out.png, body
        )
    )
    run.log_artifact(out.png)
