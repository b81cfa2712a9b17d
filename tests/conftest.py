"""Shared fixtures. The Anny cache lives in $ANNY_CACHE_DIR (default ~/.cache/hoi/anny) so it is built once."""

import os

import pytest
import torch

torch.set_num_threads(min(2, os.cpu_count() or 1))


@pytest.fixture(scope="session")
def anny_body():
    from hoi.body import build_body_model

    return build_body_model("anny")


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """The tiny DAG run to the end in a checkout of its own, with the results root relative to it (``results``),
    as a user's default run is; shared by the DAG tests (which only read it, dry-run it, or copy it)."""
    from dag import copy_checkout, snakemake, write_config

    tmp = copy_checkout(tmp_path_factory.mktemp("dag") / "checkout")
    cfg = write_config(tmp / "config.yaml", "results")
    snakemake(config_file=cfg, cwd=tmp)
    return tmp, cfg


#: what makes a test slow: the Anny body model (its first build takes ~45 s and writes ~0.8 GB), a Snakemake
#: run of the tiny DAG, a flow trained to convergence
SLOW_FIXTURES = {"anny_body", "tiny_run"}
SLOW_MODULES = {"test_workflow", "test_bad_inputs", "test_sources", "test_slurm_cluster", "test_body", "test_synth"}


def pytest_collection_modifyitems(config, items):
    """``make test-fast`` runs ``-m "not slow"``: the tests marked slow here, and those marked in their module."""
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())) or module in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
