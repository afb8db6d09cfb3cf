"""ikpy: position IK by SciPy optimisation over the chain, seeded with the previous configuration.

Joint limits are the optimiser's bounds (hard); no speed limits, no obstacles, no self-collision.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np

from .common import Peer, Problem


def ikpy_chain(problem: Problem, chain_cls=None):
    """The ikpy chain from the URDF text: base link to tip link, the fixed links inactive."""
    import ikpy.chain

    cls = chain_cls or ikpy.chain.Chain
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(problem.urdf, encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            chain = cls.from_urdf_file(str(path), base_elements=[problem.base_link])
    names = [link.name for link in chain.links]
    mask = [n in problem.joint_names for n in names]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = cls(chain.links, active_links_mask=mask, name="robot")
    index = [names.index(n) for n in problem.joint_names]
    return chain, index


class Ikpy(Peer):
    name = "ikpy"
    library = "ikpy"
    uses = "joint limits (optimiser bounds); no speed limits, no obstacles"

    @classmethod
    def available(cls) -> str | None:
        try:
            import ikpy.chain  # noqa: F401
        except ImportError as exc:
            return f"not installed ({exc})"
        return None

    def setup(self, problem: Problem) -> None:
        self.p = problem
        self.chain, self.index = ikpy_chain(problem)
        self.full = np.zeros(len(self.chain.links))

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        seed = self.full.copy()
        seed[self.index] = q_prev
        out = self.chain.inverse_kinematics(target, initial_position=seed)
        return np.array(out, dtype=np.float64)[self.index]


PEER = Ikpy
