"""``make test-slurm``: the tiny DAG on a real single-node SLURM cluster (tests/slurm/cluster.sh) through
``--workflow-profile workflow/profiles/slurm`` and snakemake-executor-plugin-slurm. Every job that is not a
local rule must go through sbatch (sacct lists it, COMPLETED, under the test's account), and the results must
equal a local run's. Skipped unless ``HOI_TEST_SLURM=1`` (the target sets it): it needs root, the Debian
packages and about 10 minutes."""

import json
import os
import re
import subprocess
import time
from pathlib import Path

import pytest
from dag import SLURM_ACCOUNT, SNAKEMAKE, copy_checkout, slurm_args, write_config

HERE = Path(__file__).resolve().parent

pytestmark = pytest.mark.skipif(
    os.environ.get("HOI_TEST_SLURM") != "1", reason="a real SLURM cluster test: make test-slurm (HOI_TEST_SLURM=1)"
)


@pytest.fixture(scope="module")
def cluster():
    subprocess.run([str(HERE / "cluster.sh"), "start"], check=True, timeout=900)
    try:
        yield
    finally:
        subprocess.run([str(HERE / "cluster.sh"), "stop"], timeout=120)


def _run(checkout: Path, *args, timeout=1800):
    cfg = checkout / "config.yaml"
    cmd = SNAKEMAKE + ["--snakefile", str(checkout / "Snakefile"), "--configfile", str(cfg), *args]
    t0 = time.time()
    proc = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (proc.stdout[-3000:], proc.stderr[-3000:])
    return proc.stdout + proc.stderr, time.time() - t0


def _records(results: Path) -> dict:
    out = {}
    for p in sorted((results / "metrics").rglob("*.json")):
        rec = json.loads(p.read_text())
        rec.pop("fit_seconds_per_frame", None)  # a timing, not a result
        out[str(p.relative_to(results))] = rec
    return out


def test_the_tiny_dag_on_slurm_equals_a_local_run(cluster, tmp_path):
    local = copy_checkout(tmp_path / "local")
    write_config(local / "config.yaml", "results")
    _, local_s = _run(local, "--cores", "2")
    remote = copy_checkout(tmp_path / "slurm")
    write_config(remote / "config.yaml", "results")
    start = time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(time.time() - 5))
    log, remote_s = _run(remote, *slurm_args(remote))
    submitted = set(re.findall(r"has been submitted with SLURM jobid (\d+)", log))
    remote_rules = len(re.findall(r"^rule \w+:", log, flags=re.M))  # non-local jobs (local ones print "localrule")
    assert remote_rules > 20 and len(submitted) == remote_rules, (len(submitted), remote_rules)
    sacct = subprocess.run(
        ["sacct", "-X", "-n", "-P", "-a", "-A", SLURM_ACCOUNT, "-S", start, "-o", "JobID,State"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    states = dict(line.split("|")[:2] for line in sacct.splitlines() if line.strip())
    assert submitted <= set(states), sorted(submitted - set(states))[:5]
    failed = {j: states[j] for j in submitted if states[j] != "COMPLETED"}
    assert not failed, failed
    assert (remote / "results/metrics/summary.csv").read_bytes() == (local / "results/metrics/summary.csv").read_bytes()
    assert _records(remote / "results") == _records(local / "results")
    print(f"\nlocal run {local_s:.0f} s, SLURM run {remote_s:.0f} s, {len(submitted)} sbatch jobs")
