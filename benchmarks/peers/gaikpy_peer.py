"""gaikpy: a genetic-algorithm IK (in the spirit of BioIK) on top of ikpy's chain.

gaikpy 0.3.4.2 was written for ikpy 3.0.1 and NumPy < 1.24; installed with ``pip install
--no-deps gaikpy`` beside ikpy 4 (plus its imports math3d and transforms3d) it needs three shims,
applied here and nowhere else: ``numpy.float`` as an alias of ``float``; each link's
``get_link_frame_matrix`` called with the angle where gaikpy passes ``{"theta": angle}``; and the
fixed links' bounds as ``(None, None)`` where ikpy 4 says ``(-inf, inf)``. Python's and NumPy's
random generators are seeded in ``setup``.

What it cannot do: its population starts uniformly at random within the joint limits, so the
previous configuration is not a seed in any useful sense (consecutive solutions jump); no speed
limits, no obstacles, no self-collision. It takes seconds per step, so the benchmark runs only its
first :data:`STEPS` reference steps.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import tempfile

import numpy as np

from .common import Peer, Problem
from .ikpy_peer import ikpy_chain

#: Reference steps run (each takes seconds).
STEPS = 8
SEED = 12345


def _import():
    """Import gaikpy (it opens ``gaikpy.log`` in the working directory and logs at INFO)."""
    import logging

    if not hasattr(np, "float"):
        np.float = float  # type: ignore[attr-defined]  # noqa: NPY001  (gone in NumPy 1.24)
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            import gaikpy.chain
        finally:
            os.chdir(here)
    log = logging.getLogger("gaikpy_logger")
    for h in list(log.handlers):
        log.removeHandler(h)
        h.close()
    log.setLevel(logging.WARNING)
    return gaikpy.chain


class Gaikpy(Peer):
    name = "gaikpy"
    library = "gaikpy"
    uses = "joint limits (gene bounds); no seed, no speed limits, no obstacles"
    max_steps = STEPS
    smoke_steps = 1

    @classmethod
    def available(cls) -> str | None:
        try:
            _import()
        except Exception as exc:
            return f"not importable ({type(exc).__name__}: {exc})"
        return None

    def setup(self, problem: Problem) -> None:
        gchain = _import()
        self.p = problem
        chain, self.index = ikpy_chain(problem, gchain.Chain)
        for i, link in enumerate(chain.links):
            original = link.get_link_frame_matrix

            def frame(params, original=original):
                return original(params["theta"] if isinstance(params, dict) else params)

            link.get_link_frame_matrix = frame
            if not chain.active_links_mask[i]:
                link.bounds = (None, None)
        self.chain = chain
        self.full = np.zeros(len(chain.links))
        random.seed(SEED)
        np.random.seed(SEED)  # noqa: NPY002  (gaikpy draws from the legacy global generator)

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        seed = self.full.copy()
        seed[self.index] = q_prev
        frame = np.eye(4)
        frame[:3, 3] = target
        with contextlib.redirect_stdout(io.StringIO()):  # it prints every call
            out = self.chain.inverse_kinematics(
                frame, initial_position=seed, method="ga_simple", include_orientation=False
            )
        return np.array(out, dtype=np.float64)[self.index]


PEER = Gaikpy
