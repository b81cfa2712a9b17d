"""Progress of long work (flow training, fits, annotation, the world, the loop's training): a tqdm bar on a terminal,
bounded progress lines in the job's log otherwise.

Inside a pipeline job (:func:`hoi.joblog.job_logging` is open) a loop never writes to the console: Snakemake's own
progress lines stay the console's, even with parallel jobs, and the job's log gets at most ``lines + 1`` progress
lines a loop, one at each ``1/lines`` of the total and one at the end, each in tqdm's format (count, elapsed, rate,
remaining time, and the loop's latest numbers). Outside a job, a loop draws a tqdm bar on ``stderr`` when it is a
terminal, and logs the same bounded lines to ``hoi.progress`` when it is not.

    for step in progress(range(n), desc="flow skateboard", unit="step"):
        ...

    with Progress(total=n, desc="fit ours/cello") as bar:
        for ...:
            bar.update(1, loss=value)
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

log = logging.getLogger("hoi.progress")

T = TypeVar("T")

#: set while a pipeline job's log is open (:func:`hoi.joblog.job_logging`): progress goes to the log, never the console
_in_job = False


def set_job_mode(active: bool) -> None:
    """Route progress to the log (``True``: a pipeline job is running) or to a terminal bar when there is one."""
    global _in_job
    _in_job = bool(active)


def _draws_bar(stream) -> bool:
    if _in_job:
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """A progress counter of ``total`` items (``None``: unknown; then lines come at 1, 2, 4, 8, ... items).

    Args:
        total: the number of items, or None.
        desc: what is progressing, e.g. ``"flow skateboard"``; starts each line.
        unit: the item's name (``"step"``, ``"frame"``, ``"video"``).
        lines: at most this many lines before the last (log mode); ``0`` logs the last line only.
        stream: where a bar goes (default ``sys.stderr``), when it is a terminal and no job is running.
    """

    def __init__(self, total: int | None, desc: str, unit: str = "it", lines: int = 10, stream=None):
        if total is not None and total < 0:
            raise ValueError(f"progress {desc!r}: total must be >= 0, got {total}")
        if lines < 0:
            raise ValueError(f"progress {desc!r}: lines must be >= 0, got {lines}")
        self.total, self.desc, self.unit, self.lines = total, desc, unit, lines
        self.n, self.postfix, self.closed = 0, {}, False
        self.t0 = time.monotonic()
        self.logged = 0  # lines written so far (log mode)
        self._next = self._threshold(1)
        stream = sys.stderr if stream is None else stream
        self.bar = None
        if _draws_bar(stream):
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, file=stream, dynamic_ncols=True, leave=True)

    def _threshold(self, k: int) -> float:
        """The item count at which the ``k``-th line (1-based) is due."""
        if self.total is None:
            return 2 ** (k - 1)
        if self.lines == 0 or k > self.lines:
            return float("inf")
        return self.total * k / self.lines

    def line(self) -> str:
        """The current state in tqdm's format, with the latest numbers."""
        from tqdm import tqdm

        post = ", ".join(f"{k}={_fmt(v)}" for k, v in self.postfix.items())
        return tqdm.format_meter(
            self.n, self.total, time.monotonic() - self.t0, prefix=self.desc, unit=self.unit, postfix=post or None
        )

    def update(self, n: int = 1, **postfix) -> None:
        """Count ``n`` more items; ``postfix`` are the latest numbers to show (e.g. ``loss=0.31``)."""
        self.n += n
        if postfix:
            self.postfix.update(postfix)
        if self.bar is not None:
            if postfix:
                self.bar.set_postfix({k: _fmt(v) for k, v in self.postfix.items()}, refresh=False)
            self.bar.update(n)
            return
        due = False
        while self.n >= self._next and not (self.total is not None and self.n >= self.total):
            due = True
            self.logged += 1
            self._next = self._threshold(self.logged + 1)
        if due:
            log.info("%s", self.line())

    def close(self) -> None:
        """The last line (log mode) or the finished bar; once."""
        if self.closed:
            return
        self.closed = True
        if self.bar is not None:
            self.bar.close()
        else:
            log.info("%s", self.line())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress(
    items: Iterable[T], desc: str, total: int | None = None, unit: str = "it", lines: int = 10, stream=None
) -> Iterator[T]:
    """Iterate ``items`` with a :class:`Progress` (``total`` defaults to ``len(items)`` where it has one)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with Progress(total, desc, unit=unit, lines=lines, stream=stream) as bar:
        for item in items:
            yield item
            bar.update(1)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
