"""The demo's DAG of two commits, side by side: both at once, one core each, each from its own fresh checkout.

Run: ``python benchmarks/side_by_side.py [--base 2d780ba] [--head HEAD] [--configfile X.yaml ...]`` (``make
bench-side-by-side``; the default world takes 35-50 minutes). This is the measurement issue-style claims of "faster"
need on a shared 2-core host: the two DAGs run in the same minutes, so the host's load falls on both.

1. ``git clone`` of this repository into a work directory, twice, checked out at ``--base`` and ``--head``: fresh
   results roots, and numba compiles its kernels in each (as in a user's first run).
2. Both run ``snakemake --cores 1 --workflow-profile workflow/profiles/default`` (plus the ``--configfile``s, after
   each checkout's own ``config/config.yaml``) at the same time, with the library of their own checkout
   (``PYTHONPATH``) and this environment's Snakemake.
3. Per run: the wall time, the CPU time (user + system of the Snakemake process and everything it waited for, from
   ``os.wait4``), each rule's **job walls** (from the Snakemake log's start and end lines of each job: start-up
   included) and its **MLflow durations** (the library call of each job, from the run's ``mlflow.db``).
4. It prints both, the ratios head / base (the peer is the base run, measured in the same minutes), the same
   without the ``flow`` rule (whose cost is a modelling choice), and whether the two ``metrics/summary.csv`` are
   byte for byte the same (they should be, where the commits only change speed).
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import re
import sqlite3
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
#: a job's start line in a Snakemake log: ``[Mon Dec 21 15:24:32 2026]`` then ``rule NAME:`` (or localrule)
_STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
_RULE = re.compile(r"^(?:local)?(?:checkpoint|rule) (\w+):")


def job_walls(log: str) -> dict[str, tuple[int, float]]:
    """``{rule: (jobs, seconds)}`` from a ``--cores 1`` Snakemake log: each job's time from its start line to the next
    ``Finished`` line (whole seconds, as the log stamps them)."""
    lines = log.splitlines()
    total, count = Counter(), Counter()
    current = None
    for i, line in enumerate(lines[:-1]):
        m = _STAMP.match(line)
        if not m:
            continue
        when = dt.datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y")
        rule = _RULE.match(lines[i + 1])
        if rule:
            current = (when, rule.group(1))
        elif lines[i + 1].startswith("Finished") and current is not None:
            total[current[1]] += (when - current[0]).total_seconds()
            count[current[1]] += 1
            current = None
    return {r: (count[r], total[r]) for r in total}


def mlflow_durations(db: Path) -> dict[str, tuple[int, float]]:
    """``{rule: (runs, seconds)}`` of the finished runs in an MLflow SQLite store, by their ``rule`` tag."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        rows = con.execute(
            "select t.value, r.start_time, r.end_time from runs r join tags t on t.run_uuid = r.run_uuid "
            "where t.key = 'rule' and r.end_time is not null"
        ).fetchall()
    finally:
        con.close()
    total, count = Counter(), Counter()
    for rule, start, end in rows:
        total[rule] += (end - start) / 1000.0
        count[rule] += 1
    return {r: (count[r], total[r]) for r in total}


def _checkout(commit: str, where: Path) -> Path:
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(where)], check=True)
    subprocess.run(["git", "-C", str(where), "checkout", "--quiet", commit], check=True)
    return where


def _start(checkout: Path, configfiles: list[str]) -> tuple[subprocess.Popen, float]:
    cmd = [str(SNAKEMAKE), "--cores", "1", "--workflow-profile", "workflow/profiles/default"]
    if configfiles:
        cmd += ["--configfile", "config/config.yaml", *configfiles]
    env = {**os.environ, "PYTHONPATH": str(checkout / "src"), "SLURM_CONF": "/dev/null"}
    log = open(checkout / "side_by_side.log", "w")  # noqa: SIM115 - closed when the process is reaped
    return subprocess.Popen(cmd, cwd=checkout, env=env, stdout=log, stderr=subprocess.STDOUT), time.perf_counter()


def _results_root(checkout: Path, configfiles: list[str]) -> Path:
    """The run's results folder: ``results`` of ``config/config.yaml`` and the config files after it, as Snakemake
    merges them (a later file wins), relative to the checkout."""
    import yaml

    results = None
    for name in ["config/config.yaml", *configfiles]:
        results = (yaml.safe_load((checkout / name).read_text()) or {}).get("results", results)
    return checkout / results


def _sums(table: dict[str, tuple[int, float]], skip: str | None = None) -> float:
    return sum(s for r, (_, s) in table.items() if r != skip)


def report(name: str, runs: dict[str, dict]) -> str:
    """The printed comparison of ``runs`` (``{"head": ..., "base": ...}``, each with ``commit, wall, cpu, walls,
    mlflow``)."""
    h, b = runs["head"], runs["base"]
    out = [f"== {name}: head {h['commit']} against base {b['commit']} (ratio = head / base)"]
    rows = [
        ("wall (s)", h["wall"], b["wall"]),
        ("CPU (s)", h["cpu"], b["cpu"]),
        ("job walls (s)", _sums(h["walls"]), _sums(b["walls"])),
        ("job walls without flow (s)", _sums(h["walls"], "flow"), _sums(b["walls"], "flow")),
        ("MLflow durations (s)", _sums(h["mlflow"]), _sums(b["mlflow"])),
        ("MLflow without flow (s)", _sums(h["mlflow"], "flow"), _sums(b["mlflow"], "flow")),
    ]
    out.append(f"{'':30s} {'head':>10s} {'base':>10s} {'ratio':>7s}")
    for label, x, y in rows:
        out.append(f"{label:30s} {x:10.0f} {y:10.0f} {x / y if y else float('nan'):7.2f}")
    out.append(f"{'rule (job walls, s)':30s} {'head':>10s} {'base':>10s} {'ratio':>7s}  jobs head/base")
    for rule in sorted(set(h["walls"]) | set(b["walls"]), key=lambda r: -h["walls"].get(r, (0, 0))[1]):
        (nh, sh), (nb, sb) = h["walls"].get(rule, (0, 0.0)), b["walls"].get(rule, (0, 0.0))
        out.append(f"{rule:30s} {sh:10.0f} {sb:10.0f} {sh / sb if sb else float('nan'):7.2f}  {nh}/{nb}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="2d780ba", help="the peer commit (default: 2d780ba)")
    ap.add_argument("--head", default="HEAD", help="the commit measured (default: HEAD; commit first)")
    ap.add_argument("--configfile", nargs="*", default=[], help="config files after config/config.yaml (e.g. a world)")
    ap.add_argument(
        "--base-configfile",
        nargs="*",
        default=None,
        help="the base's config files, where they differ (default: --configfile's; none given: its own defaults, "
        "e.g. 2d780ba's default world, which config/world_static.yaml restates)",
    )
    ap.add_argument("--workdir", type=Path, default=None, help="where the checkouts go (default: a temporary folder)")
    args = ap.parse_args(argv)
    work = args.workdir or Path(tempfile.mkdtemp(prefix="hoi-side-by-side-"))
    work.mkdir(parents=True, exist_ok=True)
    runs: dict[str, dict] = {}
    procs = {}
    for role, commit in (("head", args.head), ("base", args.base)):
        sha = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", commit], check=True, capture_output=True, text=True
        ).stdout.strip()
        checkout = _checkout(sha, work / role)
        runs[role] = {"commit": sha, "checkout": checkout}
        print(f"{role}: {sha} in {checkout}", flush=True)
    base_configs = args.configfile if args.base_configfile is None else args.base_configfile
    configs = {"head": args.configfile, "base": base_configs}
    for role, run in runs.items():
        procs[role] = _start(run["checkout"], configs[role])
    print(f"both started {dt.datetime.now():%H:%M:%S}; logs: {work}/*/side_by_side.log", flush=True)
    pending = {p.pid: role for role, (p, _) in procs.items()}
    while pending:
        pid, status, usage = os.wait4(-1, 0)
        role = pending.pop(pid, None)
        if role is None:
            continue
        run = runs[role]
        run["wall"] = time.perf_counter() - procs[role][1]
        run["cpu"] = usage.ru_utime + usage.ru_stime
        run["status"] = os.waitstatus_to_exitcode(status)
        print(f"{role} finished in {run['wall']:.0f} s (exit {run['status']})", flush=True)
    failed = [r for r, run in runs.items() if run["status"] != 0]
    if failed:
        print(f"failed: {failed}; see their side_by_side.log", file=sys.stderr)
        return 1
    for role, run in runs.items():
        run["results"] = _results_root(run["checkout"], configs[role])
        run["walls"] = job_walls((run["checkout"] / "side_by_side.log").read_text())
        run["mlflow"] = mlflow_durations(run["results"] / "mlflow.db")
    world = " + ".join(["config/config.yaml", *args.configfile])
    if configs["base"] != configs["head"]:
        world += " (base: " + " + ".join(["config/config.yaml", *configs["base"]]) + ")"
    print(report(world, runs))
    a, b = (runs[r]["results"] / "metrics" / "summary.csv" for r in ("head", "base"))
    same = a.is_file() and b.is_file() and a.read_bytes() == b.read_bytes()
    print(f"metrics/summary.csv byte for byte the same: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
