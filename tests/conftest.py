"""Shared fixtures. The Anny cache lives in $ANNY_CACHE_DIR (default ~/.cache/hoi/anny) so it is built once."""

import os

import pytest
import torch

torch.set_num_threads(min(2, os.cpu_count() or 1))


@pytest.fixture(scope="session")
def anny_body():
    from hoi.body import build_body_model

    return build_body_model("anny")
