"""Where a job's seconds go: every stage of the tiny DAG, each job rerun under a profiler.

Run: ``python benchmarks/bench_stages.py [--workdir DIR] [--config config/test.yaml]`` (``make bench-stages``).

1. The checkout is copied to a work directory and the DAG of ``--config`` (the tiny world by default) runs there
   with Snakemake, which keeps the script it generates for each job (``--skip-script-cleanup``): the job's script
   with its inputs, outputs and params.
2. Each job's script runs again, alone, in a fresh process (it rewrites the same outputs), with timers that split
   the process's time into **start-up**, the interpreter's start, every import (timed at the outermost level,
   wherever it happens) and the body model's build (``build_body_model``, less its imports), and **work**, the
   rest. Each stage's first job runs under cProfile as well: its three functions of hoi's own with the most own
   time are the stage's hottest (the split comes from the timers, not the profiler).
3. Each job's script runs once more as the workflow runs it by default, handed over to a warm server
   (:mod:`hoi.warmstart`, started by the benchmark as the workflow's ``onstart`` starts it): its **warm start-up**
   is that process's wall time less the job's work measured in step 2.
4. Per stage (rule) it prints: jobs, cold and warm start-up and work seconds per job, the work per unit (per video,
   frame or train item, counted in the job's outputs), the share of start-up in the stage's time (cold and warm),
   and the hottest functions. The peer, measured in the same run: a bare ``python -c pass`` and
   ``python -c "import torch"``; the ratio column is a job's cold start-up against the latter.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import os
import pstats
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

#: rule -> the unit its work is counted in (:func:`count_units`, from the job's outputs)
UNITS = {
    "world": "video",
    "frames": "frame",
    "annotate": "frame",
    "mean_occlusion": "train frame",
    "knn": "item",
    "flow": "train item",
    "fit": "frame",
    "metrics": "frame",
}
#: what an import runs: the loader, unmarshalling, extension modules and module bodies
IMPORT_MACHINERY = ("<frozen importlib", "builtins.exec", "_imp.", "marshal.loads", "(<module>)")


def _rows(path: Path) -> int:
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.num_rows if path.is_file() else 0


def _rows_under(folder: Path) -> int:
    return sum(_rows(p) for p in folder.glob("*.parquet"))


def count_units(rule: str, output: Path, results: Path) -> int:
    """The job's units (:data:`UNITS`) from its first output path under ``results``."""
    parts = output.relative_to(results).parts
    if rule == "world":
        return max(0, len((results / "world" / parts[1] / "manifest.csv").read_text().splitlines()) - 1)
    if rule == "frames":
        return _rows(output)
    if rule == "annotate":
        return sum(_rows_under(results / "annotations" / parts[1] / s) for s in ("train", "test"))
    if rule == "mean_occlusion":
        return _rows_under(results / "occlusion" / Path(parts[1]).name.split(".")[0] / "train")
    if rule in ("knn", "flow"):
        return _rows(results / "knn" / f"{Path(parts[-1]).name.split('.')[0]}.parquet")
    if rule == "fit":
        return _rows(output)
    if rule == "metrics":
        return _rows(results / "fit" / parts[1] / f"{Path(parts[2]).name.split('.')[0]}.parquet")
    return 1


def first_output(script: Path, results: Path) -> Path | None:
    """The first output path named in a Snakemake-generated script's preamble (its pickled job)."""
    text = script.read_bytes().decode("latin-1")
    at = text.find("OutputFiles")
    m = re.search(re.escape(str(results)) + r"/[\w./-]+", text[at:] if at >= 0 else text)
    return Path(m.group(0)) if m else None


def time_job(script: Path, out_json: Path, prof: Path | None = None) -> None:
    """Run one job's script in this (fresh) process with timers: every import at the outermost level (whatever
    imports it inside) and the body model's build (less the imports inside it), written to ``out_json``; with
    ``prof``, under cProfile too (for the hottest functions, not the split)."""
    import builtins
    import json

    state = {"imports": 0.0, "depth": 0, "body": 0.0}
    real_import = builtins.__import__

    def timed_import(*a, **kw):
        if state["depth"]:
            return real_import(*a, **kw)
        state["depth"] += 1
        t = time.perf_counter()
        try:
            return real_import(*a, **kw)
        finally:
            state["imports"] += time.perf_counter() - t
            state["depth"] -= 1

    builtins.__import__ = timed_import
    t_start = time.perf_counter()
    import hoi.body

    real_build = hoi.body.build_body_model

    def timed_build(*a, **kw):
        t, i0 = time.perf_counter(), state["imports"]
        try:
            return real_build(*a, **kw)
        finally:
            state["body"] += time.perf_counter() - t - (state["imports"] - i0)

    hoi.body.build_body_model = timed_build
    code = compile(script.read_text(encoding="latin-1"), str(script), "exec")
    glb = {"__name__": "__main__", "__file__": str(script)}
    if prof is not None:
        profiler = cProfile.Profile()
        profiler.runctx(code, glb, glb)
        profiler.dump_stats(str(prof))
    else:
        exec(code, glb)
    total = time.perf_counter() - t_start
    out_json.write_text(json.dumps({"total": total, "imports": state["imports"], "body": state["body"]}))


def profile_job(script: Path, workdir: Path, env: dict, hot: bool) -> dict:
    """Rerun one job's script alone in a fresh process (:func:`time_job`): ``{"total", "imports", "body",
    "process", "hot"}`` (seconds; ``process``: the whole process, interpreter start included; ``hot``: the three
    functions of most own time outside the import machinery, when ``hot``)."""
    import json

    rec_path, prof = script.with_suffix(".time.json"), (script.with_suffix(".prof") if hot else None)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--time-job", str(script), str(rec_path)]
    if prof is not None:
        cmd += ["--profile", str(prof)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True)
    process = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{script.name} failed when rerun:\n{proc.stderr[-2000:]}")
    rec = {**json.loads(rec_path.read_text()), "process": process, "hot": []}
    if prof is not None:
        st = pstats.Stats(str(prof))
        own = []
        for (file, line, name), (_, _, tt, _, _) in st.stats.items():
            where = f"{file}:{line}({name})"
            # the project's own functions (an import's work is the start-up's, not the job's)
            if f"{os.sep}hoi{os.sep}" in file and not any(m in where for m in IMPORT_MACHINERY):
                own.append((tt, f"{Path(file).parent.name}/{Path(file).name}:{line}({name})"))
        rec["hot"] = sorted(own, reverse=True)[:3]
    return rec


def bare_startup(env: dict, code: str, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", default=None, help="where to run (default: a temporary directory, removed)")
    ap.add_argument("--config", default="config/test.yaml")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--time-job", nargs=2, metavar=("SCRIPT", "OUT_JSON"), help=argparse.SUPPRESS)
    ap.add_argument("--profile", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.time_job:
        time_job(Path(args.time_job[0]), Path(args.time_job[1]), Path(args.profile) if args.profile else None)
        return 0
    from dag import copy_checkout

    tmp = Path(args.workdir or tempfile.mkdtemp(prefix="hoi-bench-stages-"))
    work = copy_checkout(tmp / "checkout")
    results = (tmp / "results").resolve()
    env = {**os.environ, "SLURM_CONF": "/dev/null", "PYTHONWARNINGS": "ignore"}
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    cmd = [snakemake, "--cores", str(args.cores), "--nolock", "--skip-script-cleanup"]
    cmd += ["--configfile", str(ROOT / args.config), "--config", f"results={results}"]
    print(f"running the DAG of {args.config} in {work} ...", flush=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    dag_s = time.perf_counter() - t0
    if proc.returncode != 0:
        print(proc.stdout[-3000:], proc.stderr[-3000:], file=sys.stderr)
        return 1
    scripts = sorted((work / ".snakemake" / "scripts").glob("tmp*.py"))
    print(f"DAG: {dag_s:.0f} s wall on {args.cores} cores, {len(scripts)} script jobs; profiling each ...", flush=True)
    per_rule = collections.defaultdict(list)
    for n, script in enumerate(scripts, 1):
        rule = script.name.split(".")[-2]
        out = first_output(script, results)
        rec = profile_job(script, work, env, hot=rule not in per_rule)  # the profiler on each rule's first job
        rec["units"] = count_units(rule, out, results) if out is not None else 1
        rec["script"] = str(script)
        per_rule[rule].append(rec)
        print(f"  [{n}/{len(scripts)}] {rule}: {rec['total']:.1f} s", flush=True)
    from hoi.warmstart import ENV_SOCKET, WarmStart

    warm = WarmStart.of_workflow(work / "workflow" / "scripts", {"kind": "anny"}, tmp / "warm_start.log")
    warm.start(wait_s=120)
    if not warm.ready():
        print(f"the warm server did not start: {(tmp / 'warm_start.log').read_text()[-2000:]}", file=sys.stderr)
        return 1
    warm_env = {**env, ENV_SOCKET: warm.socket_path}
    print("each job again, handed over to a warm server ...", flush=True)
    try:
        for recs in per_rule.values():
            for rec in recs:
                t0 = time.perf_counter()
                subprocess.run([sys.executable, rec["script"]], cwd=work, env=warm_env, check=True, capture_output=True)
                rec["warm_process"] = time.perf_counter() - t0
    finally:
        warm.stop()
    py = bare_startup(env, "pass")
    torch_s = bare_startup(env, "import torch")
    print(f"\npeer: python -c pass {py:.2f} s, python -c 'import torch' {torch_s:.2f} s (best of 3)\n")
    print(
        "| stage | jobs | cold start-up s/job (interpreter start and exit + imports + body) | x import torch "
        "| warm start-up s/job | work s/job | work per unit | start-up share cold / warm "
        "| hottest of hoi's functions (own time, first job) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for rule, recs in sorted(per_rule.items(), key=lambda kv: -sum(r["total"] for r in kv[1])):
        k = len(recs)
        # start-up: the interpreter's start and exit (the process less the script's own time), the imports, the body
        interp = sum(r["process"] - r["total"] for r in recs) / k
        imp = sum(r["imports"] for r in recs) / k
        bod = sum(r["body"] for r in recs) / k
        start = interp + imp + bod
        work_all = sum(max(0.0, r["total"] - r["imports"] - r["body"]) for r in recs)
        work_s = work_all / k
        unit = UNITS.get(rule, "job")
        per_unit = work_all / max(sum(r["units"] for r in recs), 1)
        share = start / max(start + work_s, 1e-9)
        warm_s = max(0.0, sum(r["warm_process"] for r in recs) / k - work_s)
        warm_share = warm_s / max(warm_s + work_s, 1e-9)
        top = ", ".join(f"{name} {tt:.1f} s" for tt, name in recs[0]["hot"])
        print(
            f"| {rule} | {k} | {start:.1f} ({interp:.1f} + {imp:.1f} + {bod:.1f}) | {start / torch_s:.1f} | "
            f"{warm_s:.2f} | {work_s:.1f} | {per_unit:.2f} s per {unit} | {100 * share:.0f}% / {100 * warm_share:.0f}% "
            f"| {top} |"
        )
    if not args.workdir:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
