"""One pending wake-up at a time for Snakemake's local scheduler: a fix of its job-rate limiter's timers.

Snakemake (9.27, the version ``environment.lock`` pins) rate-limits job submissions (``--max-jobs-per-timespan``,
default ``100/1s``). While jobs are ready but wait for a free core, every pass of its scheduling loop starts a
``threading.Timer`` that wakes the loop again one timespan later (``JobScheduler._schedule_reevalutation``). The
timer's pass starts the next timer, and every job that finishes starts one more pass, so one more chain of timers:
after ``n`` jobs have finished, about ``n`` chains wake the loop ``n`` times a second, and each pass re-selects
among all ready jobs (their resources reset, their input files' sizes read again). On this 2-core machine a DAG
of 8 world jobs and their 320 frames jobs ran 21,460 passes in 200 s: 43 s of the main process's CPU (cProfile,
less its waits), and in a 477-job run the Snakemake process used a third of a core throughout.

:func:`one_pending_wakeup` replaces the method with one that starts a timer only where none is pending (and makes
it a daemon, so that a pending wake-up does not hold up Snakemake's exit). The limiter still works: a pass that
finds the rate used up leaves a wake-up pending, which runs the loop again once the timespan has passed; every
other pass is caused by a job's end, as before. The workflow applies it when it parses the rules
(``workflow/rules/common.smk``); where Snakemake no longer has the method, it does nothing.
"""

from __future__ import annotations

import threading

_PATCHED = "_hoi_one_pending_wakeup"


def one_pending_wakeup() -> bool:
    """Patch ``snakemake.scheduling.job_scheduler.JobScheduler`` (see the module docstring); idempotent.

    Returns:
        whether the scheduler has the patched method now (False: this Snakemake has no such method).
    """
    try:
        from snakemake.scheduling.job_scheduler import JobScheduler
    except ImportError:
        return False
    if not hasattr(JobScheduler, "_schedule_reevalutation"):
        return False
    if getattr(JobScheduler, _PATCHED, False):
        return True

    def _schedule_reevalutation(self, delay) -> None:
        lock = self.__dict__.setdefault("_hoi_wakeup_lock", threading.Lock())
        with lock:
            pending = self.__dict__.get("_hoi_wakeup")
            if pending is not None and pending.is_alive():
                return  # a wake-up is already due: the pass it causes re-selects among every ready job
            timer = threading.Timer(delay, self._open_jobs.release)
            timer.daemon = True
            self._hoi_wakeup = timer
            timer.start()

    JobScheduler._schedule_reevalutation = _schedule_reevalutation
    setattr(JobScheduler, _PATCHED, True)
    return True
