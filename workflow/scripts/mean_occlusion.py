"""Mean occlusion maps of a category (train videos) and their heat-map figure."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.joblog import pipeline_job
from hoi.occlusion.jobs import category_mean_occlusion
from hoi.tables import video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p = snakemake.params
with pipeline_job(snakemake, "mean_occlusion", {"body": p.body, "videos": len(p.videos)}) as job:
    out = job.output
    tables = list(video_tables(job.input.occlusion, p.videos).values())
    job.run.log_metrics(
        category_mean_occlusion(job.wildcards.category, tables, out.npz, out.png, job_body_model(snakemake))
    )
    job.run.log_artifact(out.png)
