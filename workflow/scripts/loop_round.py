"""One round of the loop: new clicks solved, the pose model trained, every frame predicted, the next review."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.loop.stage import LoopSettings, run_round
from hoi.tables.select import by_video

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake, "loop_round", {"loop": snakemake.params.settings}) as job:
    i, o, c = job.input, job.output, job.wildcards.category
    r = int(job.wildcards.round)
    vids = snakemake.params.videos
    previous = {k: i[f"previous_{k}"] for k in ("labels", "predictions", "model", "state", "tasks")} if r else None
    state = run_round(
        c,
        r,
        {"train": i.train, "test": i.test},
        by_video(vids, i.frames),
        i.answers,
        previous,
        LoopSettings.from_dict(job.params.settings, snakemake.config["seed"]),
        {k: o[k] for k in ("labels", "model", "predictions", "tasks", "state")},
        progress=lambda step, steps, loss: job.log.info("training %d/%d: loss %.4f", step, steps, loss),
    )
    job.run.log_metrics({k: v for k, v in state.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    job.log.info("round %d: %s", r, {k: v for k, v in state.items() if k != "reviewed"})
