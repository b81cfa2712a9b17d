"""Mean occlusion maps of a category (train videos) and their heat-map figure."""

from hoi.body import build_body_model
from hoi.joblog import job_logging
from hoi.occlusion.stage import category_mean_occlusion
from hoi.tracking import job_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, t, out = snakemake.params, snakemake.wildcards, snakemake.params.tracking, snakemake.output
with job_logging(snakemake.log[0]), job_run(t["uri"], t["experiment"], t["artifacts"], "mean_occlusion",
                                            {"body": p.body, "videos": len(snakemake.input)},
                                            category=wc.category, record_to=t["record"]) as run:
    body = build_body_model(p.body["kind"], p.body["model_path"], p.body["cache_dir"])
    run.log_metrics(category_mean_occlusion(wc.category, list(snakemake.input), out.npz, out.png, body))
    run.log_artifact(out.png)
