"""The test frames' click tasks (loop.test_maps: labelled, the paper's test annotation; none otherwise)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, test_tasks

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    settings = LoopSettings.from_dict(job.params.settings, snakemake.config["seed"])
    n = test_tasks(job.input[0], job.wildcards.category, settings, job.output[0])
    job.log.info("%d test frames to click", n)
