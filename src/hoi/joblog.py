"""Logging for pipeline jobs: everything, including the error that stops a job, goes to the rule's ``log:``; and
:func:`pipeline_job`, the log and MLflow record every workflow script opens."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from hoi import progress
from hoi.tracking import recorded_run

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


@contextlib.contextmanager
def job_logging(path: str | os.PathLike) -> Iterator[logging.Logger]:
    """Send ``logging`` to ``path``; an exception leaving the block is logged (with traceback) and re-raised. While
    it is open, long loops log bounded progress lines there and draw no bar on the console (:mod:`hoi.progress`)."""
    logging.basicConfig(filename=str(path), level=logging.INFO, format=FORMAT, force=True)
    logging.captureWarnings(True)
    log = logging.getLogger("hoi.job")
    progress.set_job_mode(True)
    try:
        yield log
    except BaseException as e:
        log.error("job failed: %s: %s", type(e).__name__, e, exc_info=True)
        raise
    finally:
        progress.set_job_mode(False)


@dataclass(frozen=True)
class Job:
    """A running workflow job: Snakemake's ``params``, ``wildcards``, ``input``, ``output`` and ``threads``, its
    logger and its MLflow record (None for a job without one)."""

    params: Any
    wildcards: Any
    input: Any
    output: Any
    threads: int
    log: logging.Logger
    run: Any


def run_tags(config: Mapping[str, Any], wildcards: Any) -> dict[str, str]:
    """The tags every job's MLflow run carries beside its rule's: ``data_source`` (``data.source``),
    ``world_seed`` (``seed``, for the synthetic world only) and ``data_subset`` (the data-scale ablation's train
    subset, ``scale/n<N>``, or ``all``)."""
    source = str(config.get("data", {}).get("source", "synthetic"))
    tags = {"data_source": source, "data_subset": str(getattr(wildcards, "subset", "") or "").strip("/") or "all"}
    if source == "synthetic" and "seed" in config:
        tags["world_seed"] = str(config["seed"])
    return tags


@contextlib.contextmanager
def pipeline_job(
    snakemake,
    rule: str | None = None,
    record: Mapping[str, Any] | None = None,
    method: str | None = None,
    extra_tags: Mapping[str, str] | None = None,
) -> Iterator[Job]:
    """The opening every workflow script shares: the job's log (the rule's ``log:``, :func:`job_logging`) and,
    with ``rule``, its MLflow record (:func:`hoi.tracking.recorded_run` to ``output.tracking``, with ``record``
    as its params, the category from ``wildcards.category``, ``method``, :func:`run_tags` and ``extra_tags``); the
    record's experiment comes from the config (where records are imported, never a param). An exception leaving the
    block is logged with its traceback, marks the record FAILED and propagates. Torch-free: a job that needs the
    body model builds it inside the block (:func:`hoi.body.job_body_model`), so an error there is logged too.

    Args:
        snakemake: the script's ``snakemake`` object.
    """
    with contextlib.ExitStack() as stack:
        log = stack.enter_context(job_logging(snakemake.log[0]))
        run = None
        if rule is not None:
            extra_tags = {**run_tags(snakemake.config, snakemake.wildcards), **(extra_tags or {})}
            run = stack.enter_context(
                recorded_run(
                    snakemake.output.tracking,
                    snakemake.config["tracking"]["experiment"],
                    rule,
                    dict(record or {}),
                    category=getattr(snakemake.wildcards, "category", None),
                    method=method,
                    extra_tags=extra_tags,
                )
            )
        threads = int(getattr(snakemake, "threads", 1) or 1)
        yield Job(snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output, threads, log, run)
