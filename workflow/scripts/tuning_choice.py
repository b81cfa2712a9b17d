"""A tuned method's choice among its grid's settings, from their fits of the held-out train videos (tuning/{method})."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.fit.tuning import write_choice
from hoi.io import read_json
from hoi.joblog import pipeline_job
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
method, grid = snakemake.wildcards.method, snakemake.params.grid
with pipeline_job(snakemake, "tuning_choice", {"fit": {"tuning": {method: grid}}}, method=method) as job:
    records = [read_json(p) for p in job.input]
    choice = write_choice(method, grid, records, job.output.json, job.output.md)
    job.run.log_metrics(scalar_metrics({"chosen": choice["chosen"]}))
    job.log.info("%s: setting %s chosen, %s", choice["method"], choice["chosen"]["index"], choice["chosen"])
