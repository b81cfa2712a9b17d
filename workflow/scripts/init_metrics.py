"""Score a category's initial estimate (the detectors' body and object estimates) once for every method."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import pipeline_job
from hoi.metrics.stage import init_metrics
from hoi.tables import by_video
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
with pipeline_job(snakemake, "init_metrics", {"seed": p.seed, "metrics": {"n_samples": p.n_samples}}) as job:
    i = job.input
    record = init_metrics(
        wc.category,
        i.initial,
        by_video(p.videos, i.truth),
        job.output.record,
        job_body_model(snakemake),
        seed=p.seed,
        n_samples=p.n_samples,
    )
    job.run.log_metrics(scalar_metrics(record))
