"""The data-scale table and plot: object translation against the number of train videos."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.io.atomic import write_bytes
from hoi.joblog import job_logging
from hoi.metrics import read_metric_records
from hoi.metrics.summary.data_scale import data_scale_figure, data_scale_markdown

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    records = read_metric_records(list(snakemake.input))
    write_bytes(snakemake.output.md, data_scale_markdown(records).encode("utf-8"))
    data_scale_figure(records, snakemake.output.png)
    log.info("data scale: %d records -> %s", len(records), snakemake.output.md)
