"""Group one category's train frames (KNN over 2.5D items) and draw the gallery."""

from hoi.joblog import job_logging
from hoi.knn.stage import category_knn, write_gallery
from hoi.tables import by_video, video_tables
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
truth = by_video(p.videos, getattr(i, "truth", []))
method = getattr(p, "method", None)  # "gt" or "oracle": the knn_variant rule's groupings
with (
    job_logging(snakemake.log[0]) as log,
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "knn",
        {"knn": p.settings, "seed": p.seed},
        category=wc.category,
        method=method,
        extra_tags={"mode": p.settings["mode"]},
    ) as run,
):
    summary, cols = category_knn(
        wc.category,
        list(video_tables(i.annotations, p.videos).values()),
        o.table,
        p.settings,
        p.seed,
        truth=truth,
        n_threads=snakemake.threads,
    )
    for step, rate in enumerate(summary.pop("update_rate")):
        run.log_metrics({"update_rate": rate}, step=step)
    run.log_metrics(summary)
    write_gallery(o.gallery, cols, by_video(p.videos, i.frames))
    run.log_artifact(o.gallery)
