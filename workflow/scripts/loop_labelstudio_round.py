"""A round's tasks as a Label Studio import: the frames, the model's pose drawn over each, its clicks and score, and
with the ``keypoints`` click protocol the category's keypoint sheet (what the person clicks)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.objpose.protocol import ClickProtocol
from hoi.review.rounds import write_labelstudio_round
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i = job.input
    path = write_labelstudio_round(
        job.wildcards.category,
        i.tasks,
        by_video(job.params.videos, i.frames),
        job.output[0],
        snakemake.config["results"],  # Label Studio's local-files document root: the results folder
        ClickProtocol.from_settings(job.params.clicks),  # the config's clicks: what the person clicks
    )
    job.log.info("Label Studio round: %s (label config beside it)", path)
