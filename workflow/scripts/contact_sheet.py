"""A contact sheet PNG of a category's synthetic videos (one interacting frame per video)."""

import logging

from hoi.io import read_table
from hoi.synth.world import GT_SCHEMA, GT_VERSION
from hoi.viz.contact_sheet import world_contact_sheet, write_png

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
gt, _ = read_table(snakemake.input.gt, GT_SCHEMA, GT_VERSION, columns=["video", "frame_id", "split", "archetype",
                                                                        "interacting"])
sheet = world_contact_sheet(snakemake.input.videos, gt, snakemake.wildcards.category, snakemake.params.columns,
                            snakemake.params.rows)
write_png(snakemake.output[0], sheet)
logging.info("wrote %s", snakemake.output[0])
