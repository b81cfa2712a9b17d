"""hoi.scheduling: Snakemake's scheduler keeps one pending rate-limiter wake-up instead of one per pass, only on the
Snakemake versions the patch was verified on; and on the pinned Snakemake the patch is still needed (its passes
grow with the square of the jobs without it)."""

import json
import re
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import pytest
from dag import ROOT
from snakemake.scheduling.job_scheduler import JobScheduler

import hoi.scheduling
from hoi.scheduling import one_pending_wakeup


def _releases(sem: threading.Semaphore) -> int:
    n = 0
    while sem.acquire(blocking=False):
        n += 1
    return n


def _scheduler() -> JobScheduler:
    sched = JobScheduler.__new__(JobScheduler)  # the method needs only the loop's semaphore
    sched._open_jobs = threading.Semaphore(0)
    return sched


def test_many_passes_leave_one_pending_wakeup_and_the_next_one_comes_after_it():
    assert one_pending_wakeup() and one_pending_wakeup()  # idempotent
    sched = _scheduler()
    for _ in range(50):  # 50 passes of the loop while jobs wait: Snakemake's own method starts 50 timers
        sched._schedule_reevalutation(0.2)
    timer, _ = sched._hoi_wakeup
    assert timer.daemon  # a pending wake-up never holds up Snakemake's exit
    time.sleep(0.5)
    assert _releases(sched._open_jobs) == 1  # one wake-up, after the timespan
    assert sched._hoi_wakeup is None  # fired: no longer pending
    sched._schedule_reevalutation(0.1)  # the pass it caused may ask for the next one
    time.sleep(0.3)
    assert _releases(sched._open_jobs) == 1


def test_an_earlier_wakeup_replaces_a_later_one():
    """A queue-input wait (10 s by default) pending, then a rate-limiter pass asks for 0.1 s: the loop wakes after
    0.1 s, once."""
    assert one_pending_wakeup()
    sched = _scheduler()
    sched._schedule_reevalutation(1.0)
    sched._schedule_reevalutation(0.1)
    sched._schedule_reevalutation(0.5)  # later than the pending one: dropped
    time.sleep(0.3)
    assert _releases(sched._open_jobs) == 1
    time.sleep(1.0)
    assert _releases(sched._open_jobs) == 0  # the later ones were cancelled or dropped


def test_outside_the_verified_versions_it_does_nothing_and_warns_once(monkeypatch):
    monkeypatch.setattr(hoi.scheduling, "_warned", set())
    for version in ((9, 28, 0), (9, 27, 0), None):
        monkeypatch.setattr(hoi.scheduling, "snakemake_version", lambda v=version: v)
        with pytest.warns(RuntimeWarning, match="outside the versions the scheduler patch was verified on"):
            assert one_pending_wakeup() is False
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert one_pending_wakeup() is False  # warned once


def test_the_pinned_snakemake_is_the_installed_one_and_in_the_verified_range():
    pinned = re.search(r"^snakemake==(\d+)\.(\d+)\.(\d+) ", (ROOT / "environment.lock").read_text(), re.M)
    version = tuple(int(x) for x in pinned.groups())
    assert hoi.scheduling.snakemake_version() == version
    assert hoi.scheduling.VERIFIED[0] <= version < hoi.scheduling.VERIFIED[1]


#: runs the Snakefile of many short jobs on one core with Snakemake's CLI, in one process (its import takes seconds
#: here), for each "u:N" (unpatched) and then "p:N" (patched), counting the scheduler's passes that select jobs
COUNT_PASSES = textwrap.dedent(
    """
    import json, os, sys, time
    from snakemake.cli import main
    from snakemake.scheduling.job_scheduler import JobScheduler

    passes = [0]
    select = JobScheduler.job_selector

    def counted(self, jobs):
        passes[0] += 1
        return select(self, jobs)

    JobScheduler.job_selector = counted
    snakefile, out = sys.argv[1], []
    for spec in sys.argv[2:]:
        kind, n = spec.split(":")
        if kind == "p":
            import hoi.scheduling
            assert hoi.scheduling.one_pending_wakeup()
        workdir = os.path.join(os.path.dirname(snakefile), spec.replace(":", "_"))
        os.makedirs(workdir)
        passes[0], t0 = 0, time.perf_counter()
        try:
            main(["--snakefile", snakefile, "--directory", workdir, "--cores", "1", "--quiet", "--config", f"jobs={n}"])
        except SystemExit as e:
            assert not e.code, e.code
        out.append({"spec": spec, "passes": passes[0], "wall_s": round(time.perf_counter() - t0, 1)})
    print(json.dumps(out))
    """
)

MANY_SHORT_JOBS = textwrap.dedent(
    """
    rule all:
        input: expand("out/{i}.txt", i=range(int(config["jobs"])))

    rule job:
        output: "out/{i}.txt"
        shell: "sleep 0.1; touch {output}"
    """
)


@pytest.mark.slow
def test_the_pinned_snakemake_still_needs_the_patch(tmp_path):
    """25 and 50 jobs of 0.1 s on one core: without the patch the passes grow with the square of the jobs (each
    finished job starts one more chain of timers: measured 2.5-4x the passes for 2x the jobs), with it linearly
    (about one pass a job)."""
    snakefile = tmp_path / "Snakefile"
    snakefile.write_text(MANY_SHORT_JOBS)
    proc = subprocess.run(
        [sys.executable, "-c", COUNT_PASSES, str(snakefile), "u:25", "u:50", "p:50"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = {r["spec"]: r["passes"] for r in json.loads(proc.stdout.splitlines()[-1])}
    print(proc.stdout)
    assert runs["u:50"] > 2.4 * runs["u:25"], runs  # superlinear: 2x the jobs, more than 2x the passes
    assert runs["u:50"] > 2.5 * runs["p:50"], runs
    assert runs["p:50"] <= 1.5 * 50, runs  # patched: about one pass a job
