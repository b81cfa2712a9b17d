"""Evaluate one (method, category) fit against the truth: the metrics record, per-frame errors, a figure."""

from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.metrics.stage import category_metrics
from hoi.tables import by_video
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
with (
    job_logging(snakemake.log[0]),
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "metrics",
        {"method_settings": p.settings, "seed": p.seed},
        category=wc.category,
        method=wc.method,
    ) as run,
):
    body = job_body_model(snakemake)
    record = category_metrics(
        wc.category,
        wc.method,
        i.fit,
        by_video(p.videos, i.truth),
        o.record,
        o.frames,
        o.figure,
        body,
        p.settings,
        frames=by_video(p.videos, i.frames),
        seed=p.seed,
        n_samples=p.n_samples,
        init_path=getattr(i, "init", None),
    )
    run.log_metrics({**record["metrics"], **{f"init_{k}": v for k, v in record["init_metrics"].items()}})
    run.log_artifact(o.figure)
