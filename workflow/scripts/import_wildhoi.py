"""Convert one WildHOI release track into this project's annotation table."""

from hoi.data.wildhoi import write_wildhoi_video
from hoi.joblog import job_logging

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
wc, p = snakemake.wildcards, snakemake.params
with job_logging(snakemake.log[0]) as log:
    write_wildhoi_video(p.root, wc.category, wc.video, snakemake.output[0], split=p.split)
    log.info("converted %s/%s", wc.category, wc.video)
