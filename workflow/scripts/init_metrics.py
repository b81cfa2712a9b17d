"""Score a category's initial estimate (the detectors' body and object estimates) once for every method."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.metrics.stage import init_metrics
from hoi.tables import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i = snakemake.params, snakemake.wildcards, snakemake.input
with job_logging(snakemake.log[0]):
    body = job_body_model(snakemake)
    init_metrics(
        wc.category,
        i.initial,
        by_video(p.videos, i.truth),
        snakemake.output[0],
        body,
        seed=p.seed,
        n_samples=p.n_samples,
    )
