"""A contact sheet PNG of a category's synthetic videos (one interacting frame per video)."""

from hoi.io import read_table
from hoi.joblog import job_logging
from hoi.synth.world import GT_SCHEMA, GT_VERSION
from hoi.viz.contact_sheet import world_contact_sheet, write_png

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    gt, _ = read_table(
        snakemake.input.gt, GT_SCHEMA, GT_VERSION, columns=["video", "frame_id", "split", "archetype", "interacting"]
    )
    sheet = world_contact_sheet(
        snakemake.input.videos, gt, snakemake.wildcards.category, snakemake.params.columns, snakemake.params.rows
    )
    write_png(snakemake.output[0], sheet)
    log.info("wrote %s", snakemake.output[0])
