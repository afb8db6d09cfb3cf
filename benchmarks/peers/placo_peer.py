"""placo (Rhoban's QP-based whole-body IK) with its self-collision constraint covering obstacles.

placo 0.10.2 needs pin 3.8.0 and eiquadprog 1.3.0 (a plain ``pip install pin placo`` picks a
placo that fails at import), while vofabrik's independent check uses pin 4: so placo runs in its
own virtual environment, in a subprocess (:mod:`placo_child`), created on first use with
:data:`PINS`. That subprocess is the one exception to "all solvers in one process"; it times each
step itself, so the time excludes the exchange of JSON.

placo has no environment-obstacle API: each obstacle sphere enters the URDF as a fixed link of the
robot's base, and the collision pairs are set to every link against every sphere plus the
non-adjacent link pairs, so ``AvoidSelfCollisionsConstraint`` (hard) covers both. Per iteration:
the tip position task, joint limits, and velocity limits at ``dt = cap / vmax`` (the per-iteration
cap of :data:`common.ITERATION_CAP`); up to ``time_step / dt`` iterations per step.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .common import EXTRA_CLEARANCE, ITERATION_CAP, TIP_TOLERANCE, Peer, Problem

PINS = ["placo==0.10.2", "pin==3.8.0", "eiquadprog==1.3.0"]
#: Where the environment lives (``VOFABRIK_PLACO_VENV`` overrides).
VENV = Path(
    os.environ.get("VOFABRIK_PLACO_VENV", Path.home() / ".cache" / "vofabrik-bench" / "placo-venv")
)
CHILD = Path(__file__).with_name("placo_child.py")
#: Pairs closer than this are constrained [m].
TRIGGER = 0.10


def _python() -> Path:
    return VENV / "bin" / "python"


def _ready() -> bool:
    if not _python().exists():
        return False
    r = subprocess.run(
        [str(_python()), "-c", "import placo"], capture_output=True, text=True, check=False
    )
    return r.returncode == 0


def ensure_venv(log=print) -> None:
    """Create the environment with :data:`PINS` unless it is there and imports placo."""
    if _ready():
        return
    log(f"   creating placo's environment in {VENV} ({', '.join(PINS)}) ...")
    VENV.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    pip = [str(_python()), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run([*pip, *PINS], check=True)
    if not _ready():
        raise RuntimeError(f"placo does not import in {VENV}")


def venv_versions() -> dict[str, str]:
    """placo's and its pin's versions in the environment (empty when it is not there)."""
    if not _python().exists():
        return {}
    code = (
        "import json, importlib.metadata as m; print(json.dumps({d: m.version(d) for d in "
        "['placo', 'pin', 'eiquadprog']}))"
    )
    r = subprocess.run([str(_python()), "-c", code], capture_output=True, text=True, check=False)
    if r.returncode:
        return {}
    v = json.loads(r.stdout)
    return {"placo": v["placo"], "pin (placo's venv)": v["pin"], "eiquadprog": v["eiquadprog"]}


class Placo(Peer):
    name = "placo"
    library = "placo"
    uses = (
        "joint limits, per-iteration velocity cap, self-collision constraint "
        "(obstacles as robot bodies)"
    )
    #: Create the environment when missing (the benchmark command does; the CI smoke does not).
    create = False
    #: Largest joint change per iteration [rad], the clearance asked beyond the margin [m] and
    #: the distance below which a pair is constrained [m] (a subclass may set others).
    iteration_cap = ITERATION_CAP
    extra_clearance = EXTRA_CLEARANCE
    trigger = TRIGGER

    @classmethod
    def available(cls) -> str | None:
        if _ready():
            return None
        if cls.create:
            try:
                ensure_venv()
            except (OSError, subprocess.CalledProcessError, RuntimeError) as exc:
                return f"its environment could not be made ({exc})"
            return None
        return f"its environment {VENV} is not there (the full benchmark command makes it)"

    def setup(self, problem: Problem) -> None:
        self.p = problem
        self.info: dict = {}

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        raise NotImplementedError("placo runs the whole path in its subprocess; see run()")

    def run(self, problem: Problem, steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        job = {
            "problem": json.loads(problem.to_json()),
            "steps": len(problem.path) if steps is None else steps,
            "settings": {
                "iteration_cap": self.iteration_cap,
                "extra_clearance": self.extra_clearance,
                "trigger": self.trigger,
                "tol": TIP_TOLERANCE,
            },
        }
        t0 = time.perf_counter()
        r = subprocess.run(
            [str(_python()), str(CHILD)],
            input=json.dumps(job),
            capture_output=True,
            text=True,
            check=False,
        )
        if r.returncode:
            raise RuntimeError(f"placo subprocess failed: {r.stderr.strip()[-500:]}")
        out = json.loads(r.stdout)
        self.info = {k: v for k, v in out.items() if k not in ("q", "times")}
        self.info["subprocess_seconds"] = time.perf_counter() - t0
        Q = np.array([problem.clip(q) for q in out["q"]])
        return Q, np.array(out["times"])


PEER = Placo
