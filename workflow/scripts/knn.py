"""Group one category's train frames (KNN over 2.5D items) and draw the gallery."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.joblog import pipeline_job
from hoi.knn.stage import category_knn, write_gallery
from hoi.tables import by_video, video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
method = getattr(p, "method", None)  # "gt" or "oracle": the knn_variant rule's groupings
tags = {"mode": p.settings["mode"]}
with pipeline_job(snakemake, "knn", {"knn": p.settings, "seed": p.seed}, method=method, extra_tags=tags) as job:
    i, o = job.input, job.output
    summary, cols = category_knn(
        wc.category,
        list(video_tables(i.annotations, p.videos).values()),
        o.table,
        p.settings,
        p.seed,
        truth=by_video(p.videos, getattr(i, "truth", [])),
        n_threads=job.threads,
    )
    for step, rate in enumerate(summary.pop("update_rate")):
        job.run.log_metrics({"update_rate": rate}, step=step)
    job.run.log_metrics(summary)
    write_gallery(o.gallery, cols, by_video(p.videos, i.frames))
    job.run.log_artifact(o.gallery)
