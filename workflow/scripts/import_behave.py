"""Convert one BEHAVE object's sequences: each Kinect view's frame list, the detections and truth tables per split,
and the object's template file from the dataset's mesh."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import os

from hoi.body import job_body_model
from hoi.data.behave import write_behave_contract
from hoi.joblog import job_logging

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
wc, p, o = snakemake.wildcards, snakemake.params, snakemake.output
with job_logging(snakemake.log[0]) as log:
    os.makedirs(o.frame_lists, exist_ok=True)
    body = job_body_model(snakemake)
    counts = write_behave_contract(
        snakemake.config["data"]["behave_root"],
        wc.category,
        dict(zip(p.videos, p.splits, strict=True)),
        body,
        {v: os.path.join(o.frame_lists, f"{v}.frames.csv") for v in p.videos},
        {"train": o.detections_train, "test": o.detections_test},
        {"train": o.truth_train, "test": o.truth_test},
        o.template,
    )
    log.info("converted %d %s Kinect views: %s frames per split", len(p.videos), wc.category, counts)
