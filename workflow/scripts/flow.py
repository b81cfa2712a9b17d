"""Train one category's conditional flow (default settings or a variant); log the curves to MLflow."""

from hoi.joblog import job_logging
from hoi.prior.stage import category_flow, checkpoint_path
from hoi.tables import by_video, video_tables
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
variant = p.variant
truth = by_video(p.videos, getattr(i, "truth", []))
tags = {
    "coupling": p.settings["coupling"],
    "supervision": p.settings["supervision"],
    "condition": p.settings["condition"],
    "variant": variant,
}
with (
    job_logging(snakemake.log[0]) as log,
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "flow",
        {"flow": p.settings, "seed": p.seed},
        category=wc.category,
        method=None if variant == "default" else variant,
        extra_tags=tags,
    ) as run,
):
    summary = category_flow(
        wc.category,
        i.knn,
        list(video_tables(i.train, p.videos).values()),
        by_video(p.videos, i.frames),
        o.model,
        o.curve,
        p.settings,
        p.seed,
        checkpoint_path=checkpoint_path(o.model),
        cameras_path=o.cameras,
        callback=lambda step, m: run.log_metrics(m, step=step),
        num_threads=snakemake.threads,
        truth=truth,
        encoder_weights=getattr(i, "encoder_weights", None),
    )
    run.log_metrics({k: v for k, v in summary.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    for png in (o.curve, o.cameras):
        run.log_artifact(png)
