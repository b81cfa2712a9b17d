"""The loop scored against the synthetic world's truth: human actions, each group's pose error, flag recall."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.metrics.loop import loop_metrics
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake, "loop_metrics", {"reviewer": snakemake.params.reviewer}) as job:
    i, p = job.input, job.params
    result = loop_metrics(
        job.wildcards.category,
        list(i.states),
        list(i.tasks),
        list(i.answers),
        {"train": i.train, "test": i.test},
        by_video(p.videos, i.truth),
        p.reviewer,
        p.fov_deg,
        job.output[0],
    )
    job.run.log_metrics({k: v for k, v in result.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
