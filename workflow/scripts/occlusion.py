"""Occlusion maps of a category's imported annotations (the annotate job computes those of annotated videos)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import os

from hoi.body import job_body_model
from hoi.joblog import job_logging
from hoi.occlusion.jobs import video_occlusion
from hoi.tables import video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
with job_logging(snakemake.log[0]):
    body = job_body_model(snakemake)
    for folder in (o.train, o.test):
        os.makedirs(folder, exist_ok=True)
    for video, split in zip(p.videos, p.splits, strict=True):
        source, out = video_tables(i[split], [video])[video], video_tables(o[split], [video])[video]
        video_occlusion(wc.category, source, out, body)
