"""A contact sheet PNG of a category's synthetic videos (one interacting frame per video)."""

import numpy as np

from hoi.io import read_table
from hoi.joblog import job_logging
from hoi.tables import take_rows, truth
from hoi.viz.contact_sheet import world_contact_sheet, write_png

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
COLUMNS = ["video", "frame_id", "split", "archetype", "interacting"]
with job_logging(snakemake.log[0]) as log:
    parts = [read_table(path, truth.SCHEMA, truth.VERSION, columns=COLUMNS)[0] for path in snakemake.input.truth]
    gt = {k: np.concatenate([np.asarray(t[k]) for t in parts]) for k in COLUMNS}  # the train and test tables
    gt = take_rows(gt, np.lexsort((gt["frame_id"], gt["video"])))  # in video order, as the videos were rendered
    sheet = world_contact_sheet(
        snakemake.input.videos, gt, snakemake.wildcards.category, snakemake.params.columns, snakemake.params.rows
    )
    write_png(snakemake.output[0], sheet)
    log.info("wrote %s", snakemake.output[0])
