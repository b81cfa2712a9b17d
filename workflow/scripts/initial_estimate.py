"""Write a category's initial estimate (the detectors' body and object estimates of its test frames) as a fit table."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.fit.stage import write_initial_estimate
from hoi.joblog import job_logging
from hoi.tables import by_video, video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i = snakemake.params, snakemake.wildcards, snakemake.input
with job_logging(snakemake.log[0]):
    write_initial_estimate(
        wc.category,
        list(video_tables(i.annotations, p.videos).values()),
        by_video(p.videos, i.detections),
        snakemake.output[0],
        seed=p.seed,
    )
