"""Helpers of the DAG tests: run Snakemake on a config, read its plans, copy the checkout to run in."""

import shutil
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [str(Path(sys.executable).with_name("snakemake"))]
#: the account tests/slurm/cluster.sh creates
SLURM_ACCOUNT = "hoi-test"


def slurm_args(checkout: Path) -> list[str]:
    """The options that run a checkout's DAG through its SLURM profile on the test cluster (tests/slurm)."""
    return [
        "--workflow-profile",
        str(checkout / "workflow/profiles/slurm"),
        "--default-resources",
        f"slurm_account={SLURM_ACCOUNT}",
        "slurm_partition=cpu",
        "mem_mb=1500",
        "runtime=30",
        "--slurm-init-seconds-before-status-checks",
        "5",
    ]


def snakemake(*args, config_file=None, results=None, check=True, cwd=ROOT, env=None):
    # --opt=value: one value each, so that targets after them are not taken as more config files or values
    cmd = SNAKEMAKE + ["--cores", "2", "--nolock", "--snakefile", str(Path(cwd) / "Snakefile")]
    if config_file:
        cmd += [f"--configfile={config_file}"]
    if results:
        cmd += [f"--config=results={results}"]
    proc = subprocess.run(cmd + list(args), cwd=cwd, capture_output=True, text=True, timeout=600, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


def planned_jobs(proc) -> dict[str, int]:
    """Job counts per rule from a dry run's summary table."""
    counts, in_table = {}, False
    for line in (proc.stdout + proc.stderr).splitlines():
        parts = line.split()
        if parts[:2] == ["job", "count"]:
            in_table = True
            continue
        if in_table:
            if len(parts) == 2 and parts[1].isdigit():
                if parts[0] != "total":
                    counts[parts[0]] = int(parts[1])
            elif parts and not set(parts[0]) <= {"-"}:
                break
    return counts


def write_config(path, results, **overrides):
    cfg = yaml.safe_load((ROOT / "config/test.yaml").read_text())
    cfg["results"] = str(results)
    for key, value in overrides.items():
        node = cfg
        *head, last = key.split(".")
        for h in head:
            node = node.setdefault(h, {})
        node[last] = value
    path.write_text(yaml.safe_dump(cfg))
    return path


def copy_checkout(dest: Path) -> Path:
    """The workflow's files (Snakefile, workflow/, config/, src/) copied to ``dest``: a checkout to run in."""
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "Snakefile", dest / "Snakefile")
    for d in ("workflow", "config", "src"):
        shutil.copytree(ROOT / d, dest / d, ignore=ignore)
    return dest
