"""Shared fixtures: seeded generators and test data paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vofabrik

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def arm() -> vofabrik.Robot:
    return vofabrik.robots.float_arm()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
