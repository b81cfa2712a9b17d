"""The held-out train videos' fits of every method and category, as one table (metrics/validation_fits.md)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.fit.validation import validation_markdown
from hoi.io import atomic_path, read_json
from hoi.joblog import job_logging

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    md = validation_markdown([read_json(p) for p in snakemake.input])
    with atomic_path(snakemake.output[0]) as tmp:
        with open(tmp, "w") as f:
            f.write(md)
    log.info("\n%s", md)
