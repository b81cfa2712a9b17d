"""Render one category of the synthetic world: videos, ground truth, simulated detector outputs, split."""

import logging

from hoi.body import build_body_model
from hoi.synth.world import render_category
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
category, p = snakemake.wildcards.category, snakemake.params
t = p.tracking
with job_run(t["uri"], t["experiment"], t["artifacts"], "world", {"world": p.settings, "body": p.body, "seed": p.seed},
             category=category) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    summary = render_category(category, p.settings, p.seed, body, snakemake.output.videos, snakemake.output.gt,
                              snakemake.output.detections, snakemake.output.split)
    run.log_metrics(summary)
    logging.info("done: %s", summary)
