"""The loop's input table of one split: the producer's detections without object estimate, maps or clicks."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import loop_inputs
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    vids = job.params.videos
    i = job.input
    n = loop_inputs(by_video(vids, i.detections), by_video(vids, i.frames), vids, job.output[0], job.wildcards.category)
    job.log.info("%d frames of %d videos", n, len(vids))
