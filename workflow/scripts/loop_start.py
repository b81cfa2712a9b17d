"""Round 0 of the loop: click tasks on a random few per cent of the train frames."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, start_tasks

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    settings = LoopSettings.from_dict(job.params.settings, snakemake.config["seed"])
    n = start_tasks(job.input[0], job.wildcards.category, settings, job.output[0])
    job.log.info("round 0: %d frames to click", n)
