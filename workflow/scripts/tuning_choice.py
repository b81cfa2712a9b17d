"""A tuned method's choice among its grid's settings, from their fits of the held-out train videos (tuning/{method})."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import json

from hoi.fit.tuning import write_choice
from hoi.joblog import job_logging

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    records = []
    for path in snakemake.input:
        with open(path) as f:
            records.append(json.load(f))
    choice = write_choice(
        snakemake.wildcards.method, snakemake.params.grid, records, snakemake.output.json, snakemake.output.md
    )
    log.info("%s: setting %s chosen, %s", choice["method"], choice["chosen"]["index"], choice["chosen"])
