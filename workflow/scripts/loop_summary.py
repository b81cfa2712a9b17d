"""The loop's table over the categories (markdown)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.metrics.loop import loop_summary

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    job.log.info("\n%s", loop_summary(list(job.input), job.output[0]))
