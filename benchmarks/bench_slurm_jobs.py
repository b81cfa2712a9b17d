"""The tiny DAG on a real single-node SLURM cluster with ``--jobs 1`` and ``--jobs 2``: the speed-up from a second
concurrent job, the figure the scale table of docs/measurements.md multiplies by.

Run (as root, like ``make test-slurm``; about 10 min): ``make bench-slurm`` or
``python benchmarks/bench_slurm_jobs.py``. It starts the cluster of ``tests/slurm/cluster.sh`` (Debian's
slurm-wlm, slurmdbd, munge), runs the tiny world (``config/test.yaml`` through ``tests/dag.py``'s checkout copy)
twice from scratch through ``--workflow-profile workflow/profiles/slurm``, once per job limit, then stops the
cluster. Each run's wall time includes SLURM's scheduling and status polling, as a user's would.

The peer is the ``--jobs 1`` run, measured in the same process on the same cluster: the printed ratio is
``wall(--jobs 1) / wall(--jobs 2)``. The node has this machine's cores (2), so the ratio is the speed-up a second
core (or a second node of one core) gives; a cluster of more nodes scales by the DAG's width (8 categories, 10
videos each on the default world) up to the longest chain of jobs.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from dag import SNAKEMAKE, copy_checkout, slurm_args, write_config  # noqa: E402

CLUSTER = ROOT / "tests" / "slurm" / "cluster.sh"


def run_on_slurm(checkout: Path, jobs: int) -> float:
    """Wall seconds of the tiny DAG, from nothing, through the SLURM profile with ``--jobs jobs``."""
    snakefile, config = str(checkout / "Snakefile"), str(checkout / "config.yaml")
    cmd = [*SNAKEMAKE, "--snakefile", snakefile, "--configfile", config, "--jobs", str(jobs), *slurm_args(checkout)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise SystemExit(f"--jobs {jobs} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return time.perf_counter() - t0


def main() -> None:
    subprocess.run([str(CLUSTER), "start"], check=True, timeout=900)
    try:
        walls = {}
        with tempfile.TemporaryDirectory(prefix="hoi-bench-slurm-") as tmp:
            for jobs in (1, 2):
                checkout = copy_checkout(Path(tmp) / f"jobs{jobs}")
                write_config(checkout / "config.yaml", "results")
                walls[jobs] = run_on_slurm(checkout, jobs)
                print(f"tiny DAG on SLURM, --jobs {jobs}: {walls[jobs]:.0f} s", flush=True)
    finally:
        subprocess.run([str(CLUSTER), "stop"], timeout=120)
    print(f"speed-up --jobs 1 -> 2: {walls[1] / walls[2]:.2f}x (ratio against the --jobs 1 peer, same cluster)")


if __name__ == "__main__":
    main()
