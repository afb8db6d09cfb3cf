"""Shared fixtures: seeded generators and test data paths."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

# the parsed-URDF cache of this test session (and of the processes it starts) lives in a
# folder of its own, not in the user's cache (the fuzz tests parse thousands of URDFs)
os.environ.setdefault("VOFABRIK_CACHE_DIR", tempfile.mkdtemp(prefix="vofabrik-test-cache-"))

import vofabrik

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def arm() -> vofabrik.Robot:
    return vofabrik.robots.float_arm()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
