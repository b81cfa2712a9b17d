"""Train one category's conditional flow (default settings or a variant); log the curves to MLflow."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.prior.stage import category_flow, checkpoint_path
from hoi.tables import by_video, video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
tags = {k: p.settings[k] for k in ("coupling", "supervision", "condition")} | {"variant": p.variant}
method = None if p.variant == "default" else p.variant
with pipeline_job(snakemake, "flow", {"flow": p.settings, "seed": p.seed}, method=method, extra_tags=tags) as job:
    i, o, run = job.input, job.output, job.run
    summary = category_flow(
        wc.category,
        i.knn,
        list(video_tables(i.train, p.videos).values()),
        by_video(p.videos, i.frames),
        o.model,
        o.curve,
        p.settings,
        p.seed,
        checkpoint_path=checkpoint_path(o.model),
        cameras_path=o.cameras,
        callback=lambda step, m: run.log_metrics(m, step=step),
        num_threads=job.threads,
        truth=by_video(p.videos, getattr(i, "truth", [])),
        encoder_weights=getattr(i, "encoder_weights", None),
    )
    run.log_metrics({k: v for k, v in summary.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    for png in (o.curve, o.cameras):
        run.log_artifact(png)
