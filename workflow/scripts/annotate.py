"""Annotate one video: interaction filter, body refit, object pose from clicks, 2D HOI keypoints and 2.5D."""

from hoi.annotate.pipeline import annotate_video_files
from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, t = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.params.tracking
with job_logging(snakemake.log[0]), job_run(t["uri"], t["experiment"], t["artifacts"], "annotate",
                                            {"annotate": p.settings, "body": p.body}, category=wc.category,
                                            extra_tags={"video": wc.video}, record_to=p.record) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    summary = annotate_video_files(wc.category, wc.video, i.frames, i.detections, p.split, snakemake.output[0],
                                   p.settings, body, truth_path=i.truth)
    run.log_metrics(summary)
