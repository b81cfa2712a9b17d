"""A round's answers from a person's Label Studio export; without one yet, the DAG stops here and says what to do."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from pathlib import Path

from hoi.joblog import pipeline_job
from hoi.review.rounds import answers_from_export

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, wc = job.input, job.wildcards
    if not hasattr(i, "export"):  # where a person puts it: loop.exports/{category}/{stage}.json
        export = Path(snakemake.config["loop"]["exports"]) / wc.category / f"{wc.stage}.json"
        raise FileNotFoundError(
            f"the loop waits for a person: import {i.round}/tasks.json into Label Studio (label config "
            f"{i.round}/tasks.xml; python -m hoi.review push), annotate every task, and export it as JSON to "
            f"{export} (python -m hoi.review pull); then run the workflow again"
        )
    counts = answers_from_export(job.wildcards.category, i.export, i.tasks, job.output[0])
    job.log.info("%s: %s", i.export, counts)
