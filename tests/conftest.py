"""Shared fixtures: seeded generators and test data paths."""

from __future__ import annotations

import os
import signal
import tempfile
from pathlib import Path

import numpy as np
import pytest

# the parsed-URDF cache of this test session (and of the processes it starts) lives in a
# folder of its own, not in the user's cache (the fuzz tests parse thousands of URDFs)
os.environ.setdefault("VOFABRIK_CACHE_DIR", tempfile.mkdtemp(prefix="vofabrik-test-cache-"))

import vofabrik

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session", autouse=True)
def sigint_raises_keyboard_interrupt():
    """SIGINT handled as Python does by default (``KeyboardInterrupt``) for the whole session.

    Some tests send SIGINT to this process or to a process they start and expect that. Python
    installs the handler only when SIGINT was not ignored at start-up, and a runner that starts
    pytest as a background job of a non-interactive shell (``cmd &``) or under ``nohup`` ignores
    it, for this process and for every process it starts. A handler set here is reset to the
    default action, not inherited as ignored, in the processes the tests start.
    """
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


@pytest.fixture(scope="session")
def arm() -> vofabrik.Robot:
    return vofabrik.robots.float_arm()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
