"""The prior diagnosis table: the oracle ladder's metrics and the flows' direct measures."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

import json

from hoi.io.atomic import write_bytes
from hoi.joblog import job_logging
from hoi.metrics import read_metric_records
from hoi.metrics.summary.prior_diagnosis import prior_diagnosis_markdown

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    records = read_metric_records(list(snakemake.input.records))
    diagnoses = [json.load(open(p)) for p in snakemake.input.diagnoses]
    references = [json.load(open(p)) for p in snakemake.input.references]
    text = prior_diagnosis_markdown(
        records, snakemake.params.ladder, diagnoses, dict(snakemake.params.labels), references
    )
    write_bytes(snakemake.output.md, text.encode("utf-8"))
    log.info("prior diagnosis of %d records written to %s", len(records), snakemake.output.md)
