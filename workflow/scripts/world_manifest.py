"""The world's manifest of every category, one file (hoi.tables.manifest): the input of data.source: manifest."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.tables import merge_manifests

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    n = merge_manifests(list(job.input), snakemake.config["categories"], job.output[0])
    job.log.info("%d videos in %s", n, job.output[0])
