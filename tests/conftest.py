"""Puts ``tests/`` on ``sys.path`` (pytest's rootdir-less import mode adds a conftest's folder), so the oracles shared
by several test folders import by name: ``lazy_reference`` (the scalar reference of the lazily applied traces that
both engines translate).

Every test starts from the same global random state, so a test that builds a network with torch's default
initialisation (or draws from the global generator) computes the same numbers whichever tests ran before it in its
process: under pytest-xdist the order and grouping of tests changes from run to run."""
from __future__ import annotations

import random

import numpy as np
import pytest
import torch


@pytest.fixture(autouse=True)
def _same_global_random_state_for_every_test():
    random.seed(0)
    np.random.seed(0)
    torch.manual_seed(0)
