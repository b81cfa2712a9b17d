"""A round's answers from a person's Label Studio export; without one yet, the DAG stops here and says what to do."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.review.rounds import answers_from_export

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, export = job.input, job.params.export
    if not hasattr(i, "export"):
        raise FileNotFoundError(
            f"the loop waits for a person: import {i.round}/tasks.json into Label Studio (label config "
            f"{i.round}/tasks.xml; python -m hoi.review push), annotate every task, and export it as JSON to "
            f"{export} (python -m hoi.review pull); then run the workflow again"
        )
    counts = answers_from_export(job.wildcards.category, i.export, i.tasks, job.output[0])
    job.log.info("%s: %s", i.export, counts)
