"""The world's manifest of every category, one file (hoi.tables.manifest): the input of data.source: manifest."""

from hoi.joblog import job_logging
from hoi.tables import read_manifest, write_manifest

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    categories = snakemake.config["categories"]
    entries = [
        e
        for path in snakemake.input
        for m in [read_manifest(path, categories)]
        for c in m.entries.values()
        for e in c.values()
    ]
    write_manifest(snakemake.output[0], entries)
    log.info("%d videos in %s", len(entries), snakemake.output[0])
