"""Write a category's initial estimate (the detectors' body and object estimates of its test frames) as a fit table."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.fit.stage import write_initial_estimate
from hoi.joblog import pipeline_job
from hoi.tables import by_video, video_tables
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
with pipeline_job(snakemake, "initial_estimate", {"seed": p.seed}) as job:
    i = job.input
    summary = write_initial_estimate(
        wc.category,
        list(video_tables(i.annotations, p.videos).values()),
        by_video(p.videos, i.detections),
        job.output.table,
        seed=p.seed,
    )
    job.run.log_metrics(scalar_metrics(summary or {}))
