"""The paper's BEHAVE table (SMPL and object chamfer after Procrustes) over this run's metric records, with the
paper's published numbers beside them, quoted."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.io.atomic import write_bytes
from hoi.joblog import pipeline_job
from hoi.metrics import behave_markdown, read_metric_records

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with pipeline_job(snakemake) as job:
    records = read_metric_records(list(job.input))
    write_bytes(job.output[0], behave_markdown(records).encode("utf-8"))
    job.log.info("BEHAVE table of %d records written to %s", len(records), job.output[0])
