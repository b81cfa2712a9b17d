"""A round's answers from the synthetic world's simulated person (a simulation, not a person: hoi.synth.annotator)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.synth.annotator import answer_tasks
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, p = job.input, job.params
    counts = answer_tasks(
        job.wildcards.category,
        i.tasks,
        by_video(p.videos, i.detections),
        by_video(p.videos, i.truth),
        p.reviewer,
        p.seed,
        job.output[0],
    )
    job.log.info("simulated person, %s: %s", job.wildcards.stage, counts)
