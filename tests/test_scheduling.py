"""hoi.scheduling: Snakemake's scheduler keeps one pending rate-limiter wake-up instead of one per pass."""

import threading
import time

from snakemake.scheduling.job_scheduler import JobScheduler

from hoi.scheduling import one_pending_wakeup


def _releases(sem: threading.Semaphore) -> int:
    n = 0
    while sem.acquire(blocking=False):
        n += 1
    return n


def test_many_passes_leave_one_pending_wakeup_and_the_next_one_comes_after_it():
    assert one_pending_wakeup() and one_pending_wakeup()  # idempotent
    sched = JobScheduler.__new__(JobScheduler)  # the method needs only the loop's semaphore
    sched._open_jobs = threading.Semaphore(0)
    for _ in range(50):  # 50 passes of the loop while jobs wait: Snakemake's own method starts 50 timers
        sched._schedule_reevalutation(0.2)
    assert sched._hoi_wakeup.daemon  # a pending wake-up never holds up Snakemake's exit
    time.sleep(0.5)
    assert _releases(sched._open_jobs) == 1  # one wake-up, after the timespan
    sched._schedule_reevalutation(0.1)  # the pass it caused may ask for the next one
    time.sleep(0.3)
    assert _releases(sched._open_jobs) == 1
