"""Occlusion maps of one annotated video (imported annotations; synthetic ones get theirs in the annotate job)."""

from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.occlusion.stage import video_occlusion

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
with job_logging(snakemake.log[0]):
    body = build_body_model(
        p.body["kind"], getattr(snakemake.input, "body_model", None), snakemake.config["body"]["cache_dir"]
    )
    video_occlusion(wc.category, snakemake.input.annotations, snakemake.output[0], body)
