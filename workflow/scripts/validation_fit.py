"""Fit one category's held-out train videos (those its default flow held out) with one method, and score them (rule
validation_fit, and rule tuning_fit with a setting of the method's grid merged into its settings)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.fit.validation import validation_fit
from hoi.joblog import pipeline_job
from hoi.tables import by_video
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
record = {"fit": p.settings, "body": p.body, "seed": p.seed}
tags = {"split": "validation", **({"tuning_setting": wc.setting} if hasattr(wc, "setting") else {})}
with pipeline_job(snakemake, snakemake.rule, record, method=wc.method, extra_tags=tags) as job:
    import torch

    torch.set_num_threads(snakemake.threads)
    out = validation_fit(
        wc.category,
        wc.method,
        p.settings,
        i.annotations,
        by_video(p.videos, i.detections),
        by_video(p.videos, i.truth),
        i.reference_flow,
        o.table,
        o.json,
        job_body_model(snakemake),
        frames=by_video(p.videos, getattr(i, "frames", [])),
        flow_path=getattr(i, "flow", None),
        mean_path=getattr(i, "mean", None),
        seed=p.seed,
    )
    job.run.log_metrics(scalar_metrics(out))
    job.log.info(
        "%s/%s: %d frames of %s, %.2f cm",
        wc.category,
        wc.method,
        out["frames"],
        out["videos"],
        out["translation_cm_mean"],
    )
