"""One pending wake-up at a time for Snakemake's local scheduler: a fix of its job-rate limiter's timers, applied
only to the Snakemake versions it was verified on (:data:`VERIFIED`).

Snakemake 9.27 rate-limits job submissions (``--max-jobs-per-timespan``, default ``100/1s``). Every pass of its
scheduling loop that finds jobs ready starts a ``threading.Timer`` that wakes the loop again one timespan later
(``JobScheduler._schedule_reevalutation``), whether or not the limit held a job back. The pass that timer causes
starts the next one, and every job that finishes causes one more pass, so one more chain of timers: while jobs
wait for a free core, after ``n`` jobs have finished about ``n`` chains wake the loop ``n`` times a second, and
each pass re-selects among all ready jobs (their resources reset, their input files' sizes read again). The
passes grow with the square of the jobs: on one core, 25 and 50 jobs of 0.1 s took 56-57 and 198-209 passes, 57-58
for 50 with this fix (``tests/test_scheduling.py``); 100 and 200 jobs 847 and 3,288; on this 2-core machine a DAG
of 8 world jobs and their 320 frames jobs ran 21,460 passes in 200 s, 43 s of the main process's CPU. The write-up
for Snakemake's maintainers, with a reproducer and the fix as a diff: ``docs/snakemake-scheduler-timers.md``.

:func:`one_pending_wakeup` replaces the method with one that keeps one timer, the earliest asked for: a request
due no earlier than the pending one is dropped, an earlier one replaces it. The timer is a daemon (a pending
wake-up does not hold up Snakemake's exit) and no longer counts as pending once it fires, so the pass it causes may
ask for the next. The limiter still works: a pass that finds the rate used up leaves a wake-up pending, which runs
the loop again once the timespan has passed. The workflow applies it when it parses the rules
(``workflow/rules/common.smk``); on a Snakemake outside :data:`VERIFIED` it does nothing and warns once.
"""

from __future__ import annotations

import importlib.metadata
import re
import threading
import time
import warnings

#: the Snakemake versions the patch was verified on, ``[low, high)``: the 9.27 series from 9.27.1, the version
#: ``environment.lock`` pins (``tests/test_scheduling.py`` shows the bug there, and the fix)
VERIFIED = ((9, 27, 1), (9, 28, 0))

_PATCHED = "_hoi_one_pending_wakeup"
_warned: set[str] = set()


def snakemake_version() -> tuple[int, int, int] | None:
    """The installed Snakemake's ``major.minor.patch`` (None: not installed, or a version string not of that form)."""
    try:
        found = re.match(r"(\d+)\.(\d+)\.(\d+)", importlib.metadata.version("snakemake"))
    except importlib.metadata.PackageNotFoundError:
        return None
    return tuple(int(x) for x in found.groups()) if found else None


def one_pending_wakeup() -> bool:
    """Patch ``snakemake.scheduling.job_scheduler.JobScheduler`` (see the module docstring) where the installed
    Snakemake is one of :data:`VERIFIED`; idempotent. On another version it leaves Snakemake as it is and warns
    (once a process) that the patch is untested there.

    Returns:
        whether the scheduler has the patched method now.
    """
    version = snakemake_version()
    if version is None or not VERIFIED[0] <= version < VERIFIED[1]:
        shown = "none" if version is None else ".".join(map(str, version))
        if shown not in _warned:
            _warned.add(shown)
            low, high = (".".join(map(str, v)) for v in VERIFIED)
            warnings.warn(
                f"hoi.scheduling: Snakemake {shown} is outside the versions the scheduler patch was verified on "
                f"(>={low}, <{high}): not applied (see docs/snakemake-scheduler-timers.md)",
                RuntimeWarning,
                stacklevel=2,
            )
        return False
    from snakemake.scheduling.job_scheduler import JobScheduler

    if getattr(JobScheduler, _PATCHED, False):
        return True

    def _schedule_reevalutation(self, delay) -> None:
        due = time.monotonic() + delay
        lock = self.__dict__.setdefault("_hoi_wakeup_lock", threading.Lock())
        with lock:
            pending = self.__dict__.get("_hoi_wakeup")
            if pending is not None:
                if pending[1] <= due:
                    return  # a wake-up no later is due: the pass it causes re-selects among every ready job
                pending[0].cancel()

            def wake() -> None:
                with lock:
                    if self.__dict__.get("_hoi_wakeup", (None,))[0] is timer:
                        self._hoi_wakeup = None  # fired: the pass it causes may ask for the next
                self._open_jobs.release()

            timer = threading.Timer(delay, wake)
            timer.daemon = True
            self._hoi_wakeup = (timer, due)
            timer.start()

    JobScheduler._schedule_reevalutation = _schedule_reevalutation
    setattr(JobScheduler, _PATCHED, True)
    return True
