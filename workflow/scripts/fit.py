"""Fit one category's test frames with one method (body, object pose and scale; prior, contact or PHOSA)."""

from hoi.body import build_body_model
from hoi.fit import category_fit
from hoi.joblog import job_logging
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o, t = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output, snakemake.params.tracking
with job_logging(snakemake.log[0]) as log, job_run(t["uri"], t["experiment"], t["artifacts"], "fit",
                                                   {"fit": p.settings, "body": p.body, "seed": p.seed},
                                                   category=wc.category, method=wc.method,
                                                   record_to=t["record"]) as run:
    import torch

    torch.set_num_threads(snakemake.threads)
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    summary = category_fit(wc.category, wc.method, p.settings, list(i.annotations), i.detections, o[0], body,
                           frames_dir=p.frames_dir, flow_path=getattr(i, "flow", None),
                           mean_path=getattr(i, "mean", None), seed=p.seed, truth_path=getattr(i, "truth", None),
                           progress=lambda r: run.log_metrics({k: v for k, v in r.items() if k != "step"},
                                                              step=r["step"]))
    run.log_metrics(summary)
