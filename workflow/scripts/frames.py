"""Decode one video at the configured sampling rate into frames/{category}/{video}.parquet."""

from hoi.frames import extract_frames
from hoi.joblog import job_logging
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, t = snakemake.params, snakemake.wildcards, snakemake.params.tracking
with job_logging(snakemake.log[0]), job_run(t["uri"], t["experiment"], t["artifacts"], "frames",
                                            {"frames": p.settings, "video": wc.video}, category=wc.category,
                                            extra_tags={"video": wc.video}, record_to=t["record"]) as run:
    summary = extract_frames(p.video, snakemake.output[0], p.settings["sample_fps"], p.settings["jpeg_quality"])
    run.log_metrics({k: v for k, v in summary.to_dict().items() if isinstance(v, (int, float))})
