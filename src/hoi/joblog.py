"""Logging for pipeline jobs: everything, including the error that stops a job, goes to the rule's ``log:``."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


@contextlib.contextmanager
def job_logging(path: str | os.PathLike) -> Iterator[logging.Logger]:
    """Send ``logging`` to ``path``; an exception leaving the block is logged (with traceback) and re-raised."""
    logging.basicConfig(filename=str(path), level=logging.INFO, format=FORMAT, force=True)
    logging.captureWarnings(True)
    log = logging.getLogger("hoi.job")
    try:
        yield log
    except BaseException as e:
        log.error("job failed: %s: %s", type(e).__name__, e, exc_info=True)
        raise
