"""The paper's BEHAVE table (SMPL and object chamfer after Procrustes) over this run's metric records, with the
paper's published numbers beside them, quoted."""

from hoi.fit.stage import phosa_fine_skipped
from hoi.io.atomic import write_bytes
from hoi.joblog import job_logging
from hoi.metrics import behave_markdown, read_metric_records

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    records = read_metric_records(list(snakemake.input))
    skipped = sorted({r["category"] for r in records if r["settings"]["interaction"] == "phosa"})
    notes = [
        f"PHOSA (adapted): {why}; its coarse and depth terms remain." for c in skipped if (why := phosa_fine_skipped(c))
    ]
    write_bytes(snakemake.output[0], behave_markdown(records, notes).encode("utf-8"))
    log.info("BEHAVE table of %d records written to %s", len(records), snakemake.output[0])
