"""Shared fixtures. The Anny cache lives in $ANNY_CACHE_DIR (default ~/.cache/hoi/anny) so it is built once.

``make test`` runs the suite on two pytest-xdist workers (``-n 2``): the session fixtures that are expensive to
build (the tiny DAG run, the Anny body's first build) are built once, by whichever worker comes first, under a
file lock in the workers' shared temporary folder; the other worker waits and reuses them."""

import contextlib
import os
from pathlib import Path

import pytest
import torch
from filelock import FileLock

from hoi.warmstart.client import keep_freed_memory

# Every Snakemake start imports the installed SLURM executor plugin, which asks `scontrol show config` for the
# cluster's MinJobAge; where SLURM is installed but no controller runs (this machine between make test-slurm runs)
# that costs about 9 s of connection retries per start. The local DAG tests are not about SLURM: point scontrol
# at an empty configuration, which it refuses at once. make test-slurm (HOI_TEST_SLURM=1) keeps the real one.
if not os.environ.get("HOI_TEST_SLURM"):
    os.environ.setdefault("SLURM_CONF", os.devnull)

# The tests' own process keeps the memory it frees, as every job's does (hoi.warmstart.client.keep_freed_memory)
keep_freed_memory()

#: one thread per worker when the workers share the cores
WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
torch.set_num_threads(max(1, min(2, os.cpu_count() or 1) // WORKERS))


def _shared_dir(tmp_path_factory) -> Path:
    """A folder every worker of this pytest run sees (the plain basetemp without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def _once(tmp_path_factory, name: str):
    """``(folder, done)`` under a lock shared by the workers: build into ``folder`` unless ``done``."""
    shared = _shared_dir(tmp_path_factory)
    with FileLock(str(shared / f"{name}.lock")):
        folder = shared / name
        yield folder, (folder / ".done").exists()
        folder.mkdir(parents=True, exist_ok=True)
        (folder / ".done").touch()


@pytest.fixture(scope="session")
def anny_body(tmp_path_factory):
    from hoi.body import build_body_model

    with _once(tmp_path_factory, "anny"):  # the first build writes Anny's cache: one worker at a time
        return build_body_model("anny")


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """The tiny DAG run to the end in a checkout of its own, with the results root relative to it (``results``),
    as a user's default run is; shared by the DAG tests (which only read it, dry-run it, or copy it) and by the
    workers."""
    from dag import copy_checkout, snakemake, write_config

    with _once(tmp_path_factory, "tiny_run") as (folder, done):
        tmp = folder / "checkout"
        cfg = tmp / "config.yaml"
        if not done:
            copy_checkout(tmp)
            write_config(cfg, "results")
            snakemake(config_file=cfg, cwd=tmp)
    return tmp, cfg


@pytest.fixture(scope="session")
def tiny_loop(tmp_path_factory):
    """The tiny world's human-in-the-loop annotation (target ``loop``) run to the end in a checkout of its own."""
    from dag import copy_checkout, snakemake, write_config

    with _once(tmp_path_factory, "tiny_loop") as (folder, done):
        tmp = folder / "checkout"
        cfg = tmp / "config.yaml"
        if not done:
            copy_checkout(tmp)
            write_config(cfg, "results")
            snakemake("loop", config_file=cfg, cwd=tmp)
    return tmp, cfg


#: what makes a test slow: the Anny body model (its first build takes ~45 s and writes ~0.8 GB), a Snakemake
#: run of the tiny DAG, a flow trained to convergence
SLOW_FIXTURES = {"anny_body", "tiny_run", "tiny_loop"}
SLOW_MODULES = {"test_workflow", "test_bad_inputs", "test_sources", "test_slurm_cluster", "test_body", "test_synth"}


def pytest_collection_modifyitems(config, items):
    """``make test-fast`` runs ``-m "not slow"``: the tests marked slow here, and those marked in their module."""
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())) or module in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
