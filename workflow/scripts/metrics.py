"""Evaluate one (method, category) fit against the truth: the metrics record, per-frame errors, a figure."""

from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.metrics.stage import category_metrics
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o, t = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output, snakemake.params.tracking
with job_logging(snakemake.log[0]), job_run(t["uri"], t["experiment"], t["artifacts"], "metrics",
                                            {"method_settings": p.settings, "seed": p.seed},
                                            category=wc.category, method=wc.method, record_to=t["record"]) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    record = category_metrics(wc.category, wc.method, i.fit, i.truth, o.record, o.frames, o.figure, body,
                              p.settings, frames_dir=p.frames_dir, seed=p.seed, n_samples=p.n_samples,
                              init_path=getattr(i, "init", None))
    run.log_metrics({**record["metrics"], **{f"init_{k}": v for k, v in record["init_metrics"].items()}})
    run.log_artifact(o.figure)
