"""A bounded tree search over tip targets when the local steps stall (deterministic).

From the stalled configuration the search grows a tree whose edges are the planner's own
checked steps (:class:`vofabrik.diffik.stepper.DiffStepper`): it samples a tip target (a
seeded generator, in a box round the tip and the goal), extends the node whose tip is nearest
to it by a few steps towards the target, then tries the goal from each new node with greedy
steps. The first node that gets the tip within the tolerance of the goal ends the search; its
path from the root is a sequence of steps that each passed the motion check from the one
before, so the planner can append it as it is. The budget is a number of steps (not a time),
so the same input gives the same path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vofabrik.diffik.stepper import DiffStep, DiffStepper
from vofabrik.errors import InvalidInputError


@dataclass(frozen=True)
class SearchSettings:
    """Budget and shape of the search.

    Attributes:
        steps: Most steps solved in one search (edges tried, whether kept or not).
        plan_steps: Most steps solved by all the searches of one plan together.
        extend: Steps of one extension towards a sample.
        greedy: Most steps of one greedy try of the goal.
        grow: How far the sampling box reaches beyond the tip and the goal [m].
        progress: A greedy try stops when three steps gain less than this together [m].
        seed: Seed of the sample generator.
    """

    steps: int = 150
    plan_steps: int = 300
    extend: int = 6
    greedy: int = 30
    grow: float = 0.3
    progress: float = 0.004
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("steps", "plan_steps", "extend", "greedy"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v > 0):
                raise InvalidInputError(name, v, "must be a positive integer")
        for name in ("grow", "progress"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InvalidInputError(name, v, "must be a positive finite number [m]")


@dataclass(frozen=True)
class SearchResult:
    """What a search found.

    Attributes:
        path: The steps from the stalled configuration to the goal, in order (empty: none).
        solved: Steps solved in all (the cost of the search).
        nodes: Configurations in the tree at the end.
    """

    path: tuple[DiffStep, ...]
    solved: int
    nodes: int

    @property
    def found(self) -> bool:
        return bool(self.path)


class _Tree:
    """Configurations, their tips, parents and the steps that led to them."""

    def __init__(self, q: np.ndarray, tip: np.ndarray) -> None:
        self.q = [q]
        self.tips = [tip]
        self.parent = [-1]
        self.edge: list[DiffStep | None] = [None]

    def add(self, parent: int, step: DiffStep, tip: np.ndarray) -> int:
        self.q.append(step.q)
        self.tips.append(tip)
        self.parent.append(parent)
        self.edge.append(step)
        return len(self.q) - 1

    def nearest(self, point: np.ndarray) -> int:
        d = np.linalg.norm(np.asarray(self.tips) - point, axis=1)
        return int(np.argmin(d))

    def path(self, node: int) -> tuple[DiffStep, ...]:
        out = []
        while node > 0:
            edge = self.edge[node]
            assert edge is not None
            out.append(edge)
            node = self.parent[node]
        return tuple(reversed(out))


class Search:
    """One search from ``q`` towards ``goal`` (see the module's docstring)."""

    def __init__(
        self,
        stepper: DiffStepper,
        tip_of,
        step_length: float,
        tolerance: float,
        settings: SearchSettings | None = None,
        budget: int | None = None,
    ) -> None:
        self.stepper = stepper
        self.tip_of = tip_of
        self.step_length = step_length
        self.tolerance = tolerance
        self.settings = settings if settings is not None else SearchSettings()
        #: steps this search may solve: its own budget, or what is left of the plan's
        self.budget = self.settings.steps if budget is None else min(budget, self.settings.steps)
        self.solved = 0

    def _towards(self, q: np.ndarray, target: np.ndarray, t: float) -> DiffStep | None:
        tip = self.tip_of(q)
        gap = target - tip
        dist = float(np.linalg.norm(gap))
        if dist <= 1e-9:
            return None
        self.solved += 1
        aim = tip + gap * (min(self.step_length, dist) / dist)
        return self.stepper.step(q, aim, t)

    def _run(self, tree: _Tree, node: int, target: np.ndarray, count: int, t: float, goal: bool):
        """Up to ``count`` steps from ``node`` towards ``target``; the nodes added."""
        added = []
        gains: list[float] = []
        for _ in range(count):
            if self.solved >= self.budget:
                break
            before = float(np.linalg.norm(target - tree.tips[node]))
            found = self._towards(tree.q[node], target, t)
            if found is None:
                break
            tip = self.tip_of(found.q)
            node = tree.add(node, found, tip)
            added.append(node)
            after = float(np.linalg.norm(target - tip))
            if goal and after <= self.tolerance:
                break
            gains.append(before - after)
            if len(gains) >= 3 and sum(gains[-3:]) < self.settings.progress:
                break
        return added

    def _relax(self, tree: _Tree, node: int, count: int, t: float) -> list[int]:
        """Up to ``count`` relaxing steps from ``node``, the tip held (the nodes added)."""
        added = []
        hold = tree.tips[node]
        for _ in range(count):
            if self.solved >= self.budget:
                break
            self.solved += 1
            found = self.stepper.step(tree.q[node], hold, t, relax=True)
            if found is None:
                break
            node = tree.add(node, found, self.tip_of(found.q))
            added.append(node)
        return added

    def run(self, q: np.ndarray, goal: np.ndarray, t: float) -> SearchResult:
        s = self.settings
        rng = np.random.default_rng(s.seed)
        tip0 = self.tip_of(q)
        tree = _Tree(q, tip0)
        lo = np.minimum(tip0, goal) - s.grow
        hi = np.maximum(tip0, goal) + s.grow
        while self.solved < self.budget:
            sample = lo + rng.random(3) * (hi - lo)
            grown = self._run(tree, tree.nearest(sample), sample, s.extend, t, goal=False)
            if not grown:
                continue
            grown += self._relax(tree, grown[-1], s.extend, t)
            reach = self._run(tree, grown[-1], goal, s.greedy, t, goal=True)
            if reach and np.linalg.norm(goal - tree.tips[reach[-1]]) <= self.tolerance:
                return SearchResult(tree.path(reach[-1]), self.solved, len(tree.q))
        return SearchResult((), self.solved, len(tree.q))
