"""Fit one category's test frames with one method (body, object pose and scale; prior, contact or PHOSA)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.fit import category_fit
from hoi.joblog import pipeline_job
from hoi.settings.tuning import tuned_settings
from hoi.tables import by_video, video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
# with fit.tuning on, a tuned method fits with the weights its choice file (an input) names
settings, tags = tuned_settings(p.settings, getattr(snakemake.input, "tuning", None), wc.method)
record = {"fit": settings, "body": p.body, "seed": p.seed}
with pipeline_job(snakemake, "fit", record, method=wc.method, extra_tags=tags) as job:
    import torch  # inside the job's log: an import error is logged

    i, run = job.input, job.run
    torch.set_num_threads(job.threads)
    summary = category_fit(
        wc.category,
        wc.method,
        settings,
        list(video_tables(i.annotations, p.videos).values()),
        by_video(p.videos, i.detections),
        job.output.table,
        job_body_model(snakemake),
        frames=by_video(p.videos, getattr(i, "frames", [])),
        flow_path=getattr(i, "flow", None),
        mean_path=getattr(i, "mean", None),
        seed=p.seed,
        truth=by_video(p.videos, getattr(i, "truth", [])),
        progress=lambda r: run.log_metrics({k: v for k, v in r.items() if k != "step"}, step=r["step"]),
    )
    run.log_metrics(summary)
