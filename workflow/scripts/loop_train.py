"""A round's training job: the round's clicks solved to poses, the pose model trained on every labelled train frame."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, train_round
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake, "loop_train", {"loop": snakemake.params.settings}) as job:
    i, o, r = job.input, job.output, int(job.wildcards.round)
    previous = {k: i[f"previous_{k}"] for k in ("labels", "model", "predictions", "state")} if r else None
    info = train_round(
        job.wildcards.category,
        r,
        i.train,
        by_video(job.params.videos, i.frames),
        i.answers,
        previous,
        LoopSettings.from_dict(job.params.settings, snakemake.config["seed"]),
        {"labels": o.labels, "model": o.model},
    )
    job.run.log_metrics({k: v for k, v in info.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    job.log.info("round %d: %s", r, info)
