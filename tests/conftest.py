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
