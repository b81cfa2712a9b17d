"""A category's human-evaluation round: per test frame, both methods' reconstructions drawn over the frame and from
views placed from the two fitted bodies, left/right drawn per frame, as Label Studio tasks, and the private key."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import pipeline_job
from hoi.metrics.human_eval_round import write_eval_round
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    i, o, p = job.input, job.output, job.params
    counts = write_eval_round(
        job.wildcards.category,
        dict(zip(p.settings["methods"], i.fits)),
        by_video(p.videos, i.frames),
        job_body_model(snakemake),
        o.round,
        o.key,
        snakemake.config["results"],  # Label Studio's local-files document root: the results folder
        p.settings,
    )
    job.log.info("human-evaluation round %s (key %s): %s", o.round, o.key, counts)
