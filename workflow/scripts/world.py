"""Render one category of the synthetic world: its videos, detections, truth and manifest (the input contract)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import pipeline_job
from hoi.synth.world import render_category

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p = snakemake.params
with pipeline_job(snakemake, "world", {"world": p.settings, "body": p.body, "seed": p.seed}) as job:
    out = job.output
    summary = render_category(
        job.wildcards.category,
        p.settings,
        p.seed,
        job_body_model(snakemake),
        out.videos,
        {"train": out.truth_train, "test": out.truth_test},
        {"train": out.detections_train, "test": out.detections_test},
        out.manifest,
    )
    job.run.log_metrics(summary)
    job.log.info("done: %s", summary)
