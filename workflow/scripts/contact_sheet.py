"""A contact sheet PNG of a category's synthetic videos (one interacting frame per video)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.viz.contact_sheet import write_world_contact_sheet

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    p, out = job.params, job.output[0]
    n = write_world_contact_sheet(job.input.videos, job.input.truth, job.wildcards.category, p.columns, p.rows, out)
    job.log.info("wrote %s (%d videos)", out, n)
