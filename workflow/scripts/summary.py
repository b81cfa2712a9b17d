"""The paper's tables (main comparison and ablations) over the metric records, as CSV and Markdown."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from pathlib import Path

from hoi.joblog import job_logging
from hoi.metrics import read_metric_records, write_summary
from hoi.metrics.summary.unseen import read_probe_frames, unseen_markdown, unseen_probe

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
with job_logging(snakemake.log[0]) as log:
    records = read_metric_records(list(snakemake.input.records))
    # the unseen-interaction probe's table, with world.unseen_archetype (the run's per-frame errors; only where some
    # frame is unseen)
    probe = unseen_probe(
        read_probe_frames(getattr(snakemake.input, "unseen_frames", [])),
        {r["category"]: r["unseen_archetypes"] for r in records if r.get("unseen_archetypes")},
    )
    sections = [unseen_markdown(probe)] if probe else []
    # the summary's loop table, with data.object_annotation: loop, and the human evaluation's, with
    # human_eval.enabled (the ablation tables have none)
    extra = [*getattr(snakemake.input, "loop", []), *getattr(snakemake.input, "human_eval", [])]
    extra += getattr(snakemake.input, "tuning", [])  # the Tuning section, with fit.tuning.enabled
    sections += [Path(p).read_text() for p in extra]
    write_summary(records, snakemake.output.csv, snakemake.output.md, snakemake.params.reference, sections)
    log.info("tables of %d records written to %s", len(records), snakemake.output.md)
