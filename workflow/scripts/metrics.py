"""Evaluate one (method, category) fit against the truth: the metrics record, per-frame errors, a figure."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import pipeline_job
from hoi.metrics.stage import category_metrics
from hoi.settings.tuning import tuned_settings
from hoi.tables import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
# a tuned method's record carries the weights its fit used (its choice file, an input with fit.tuning on)
settings, tags = tuned_settings(p.settings, getattr(snakemake.input, "tuning", None), wc.method)
record = {"fit": settings, "seed": p.seed}
with pipeline_job(snakemake, "metrics", record, method=wc.method, extra_tags=tags) as job:
    i, o = job.input, job.output
    result = category_metrics(
        wc.category,
        wc.method,
        i.fit,
        by_video(p.videos, i.truth),
        o.record,
        o.frames,
        o.figure,
        job_body_model(snakemake),
        settings,
        frames=by_video(p.videos, i.frames),
        seed=p.seed,
        n_samples=p.n_samples,
        init_path=getattr(i, "init", None),
    )
    job.run.log_metrics({**result["metrics"], **{f"init_{k}": v for k, v in result["init_metrics"].items()}})
    if result.get("frames_unseen"):  # the unseen-interaction probe's frames, apart from the headline's
        job.run.log_metrics(
            {
                "frames_unseen": result["frames_unseen"],
                **{f"unseen_{k}": v for k, v in result["unseen_metrics"].items()},
            }
        )
    job.run.log_artifact(o.figure)
