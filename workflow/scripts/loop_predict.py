"""A round's prediction job: every frame's pose, map, score and clicks; the next round's review tasks; the state."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, predict_round
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake, "loop_predict", {"loop": snakemake.params.settings}) as job:
    i, o, r = job.input, job.output, int(job.wildcards.round)
    keys = ("predictions", "predictions_test", "tasks", "state")
    state = predict_round(
        job.wildcards.category,
        r,
        {"train": i.train, "test": i.test},
        by_video(job.params.videos, i.frames),
        i.model,
        i.labels,
        i.answers,
        {k: i[f"previous_{k}"] for k in keys} if r else None,
        LoopSettings.from_dict(job.params.settings, snakemake.config["seed"]),
        {k: o[k] for k in ("train", "test", "tasks", "state")},
    )
    job.run.log_metrics({k: v for k, v in state.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    job.log.info("round %d: %s", r, {k: v for k, v in state.items() if k != "reviewed"})
