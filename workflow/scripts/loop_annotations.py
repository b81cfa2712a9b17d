"""The loop's object annotation of one split as a detections table (a copy of the producer's, never overwritten)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, merge_detections
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, p = job.input, job.params
    counts = merge_detections(
        job.wildcards.category,
        job.wildcards.split,
        by_video(p.videos, i.detections),
        p.videos,
        i.labels,
        i.predictions,
        getattr(i, "test_answers", None),
        i.inputs,
        by_video(p.videos, i.frames),
        LoopSettings.from_dict(p.settings, snakemake.config["seed"]),
        job.output[0],
    )
    job.log.info("pose sources: %s", counts)
