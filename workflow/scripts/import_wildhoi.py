"""Convert one category's WildHOI release tracks into this project's annotation tables, one folder per split."""

import os

from hoi.data.wildhoi import write_wildhoi_video
from hoi.joblog import job_logging
from hoi.tables import video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
wc, p, o = snakemake.wildcards, snakemake.params, snakemake.output
with job_logging(snakemake.log[0]) as log:
    tables = {split: video_tables(o[split], p.videos) for split in ("train", "test")}
    for folder in (o.train, o.test):
        os.makedirs(folder, exist_ok=True)
    for video, split in zip(p.videos, p.splits, strict=True):
        write_wildhoi_video(p.root, wc.category, video, tables[split][video], split=split)
        log.info("converted %s/%s (%s)", wc.category, video, split)
