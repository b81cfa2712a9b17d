"""Annotate one video (filter, body refit, object pose from clicks, 2D HOI keypoints, 2.5D) and compute its
occlusion maps from the fitted meshes."""

from hoi.annotate.pipeline import annotate_video_files
from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.occlusion.stage import video_occlusion
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o, t = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output, snakemake.params.tracking
with job_logging(snakemake.log[0]), job_run(t["uri"], t["experiment"], t["artifacts"], "annotate",
                                            {"annotate": p.settings, "body": p.body}, category=wc.category,
                                            extra_tags={"video": wc.video}, record_to=p.record) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    summary = annotate_video_files(wc.category, wc.video, i.frames, i.detections, p.split, o.annotations,
                                   p.settings, body, truth_path=i.truth)
    occ = video_occlusion(wc.category, o.annotations, o.occlusion, body)
    run.log_metrics({**summary, **{f"occlusion_{k}": v for k, v in occ.items()}})
