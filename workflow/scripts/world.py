"""Render one category of the synthetic world: videos, ground truth, simulated detector outputs, split."""

from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.synth.world import render_category
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
category, p, out, t = snakemake.wildcards.category, snakemake.params, snakemake.output, snakemake.params.tracking
with job_logging(snakemake.log[0]) as log, job_run(t["uri"], t["experiment"], t["artifacts"], "world",
                                                   {"world": p.settings, "body": p.body, "seed": p.seed},
                                                   category=category, record_to=t["record"]) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    summary = render_category(category, p.settings, p.seed, body, out.videos, out.gt, out.detections, out.split)
    run.log_metrics(summary)
    log.info("done: %s", summary)
