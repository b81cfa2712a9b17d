"""Render one category of the synthetic world: its videos, detections, truth and manifest (the input contract)."""

from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.synth.world import render_category
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
category, p, out = snakemake.wildcards.category, snakemake.params, snakemake.output
with (
    job_logging(snakemake.log[0]) as log,
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "world",
        {"world": p.settings, "body": p.body, "seed": p.seed},
        category=category,
    ) as run,
):
    body = job_body_model(snakemake)
    summary = render_category(
        category,
        p.settings,
        p.seed,
        body,
        out.videos,
        {"train": out.truth_train, "test": out.truth_test},
        {"train": out.detections_train, "test": out.detections_test},
        out.manifest,
    )
    run.log_metrics(summary)
    log.info("done: %s", summary)
