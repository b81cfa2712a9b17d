"""Convert one category's WildHOI release tracks: the annotation tables (one folder per split), and the input
contract's detections (per split) and truth (the test annotations)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import os

from hoi.data.wildhoi import write_wildhoi_contract
from hoi.joblog import job_logging
from hoi.tables import video_tables

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
wc, p, o = snakemake.wildcards, snakemake.params, snakemake.output
with job_logging(snakemake.log[0]) as log:
    for folder in (o.train, o.test):
        os.makedirs(folder, exist_ok=True)
    counts = write_wildhoi_contract(
        p.root,
        wc.category,
        dict(zip(p.videos, p.splits, strict=True)),
        {split: video_tables(o[split], p.videos) for split in ("train", "test")},
        {"train": o.detections_train, "test": o.detections_test},
        o.truth_test,
    )
    log.info("converted %d %s tracks: %s", len(p.videos), wc.category, counts)
