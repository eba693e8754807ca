"""Deciding whether a state can still reach a goal, for the diagnostics of ``gandi.diagnose``.

A state is solvable when the domain's fast completion (``complete(instance, state)``, where the
domain has one: bin packing's greedy packers in several orders) or, failing that, a
backtracking search with the uniform sampler and a stated sample budget reaches a goal from it.
A dead end is a state where both fail: a verdict of the solver at that budget, not a proof.
Verdicts are memoised per (instance seed, state); a successful search also marks every state
on its path solvable. Each search's rng is seeded from the instance seed and the state's repr,
so a verdict does not depend on the order of the questions.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gandi.plan.search import Budget, Sampler, search
from gandi_tasks.base import PlanningDomain, offers


@dataclass
class SolverCounts:
    """How the verdicts were reached (reported beside every dead-end number)."""

    questions: int = 0  # states asked about, memoised answers included
    by_goal: int = 0
    by_completion: int = 0  # the domain's fast completion placed the rest
    by_search: int = 0  # the completion failed (or is absent) and the search succeeded
    dead_ends: int = 0
    seconds: float = 0.0


@dataclass(frozen=True)
class SolverSettings:
    policy: str
    k: int
    reconsider_penalty: float
    max_samples: int  # the backtracking search's budget per state


class SolvabilityOracle:
    def __init__(self, domain: PlanningDomain, uniform: Sampler, settings: SolverSettings, seed: int = 0):
        self.domain, self.uniform, self.settings, self.seed = domain, uniform, settings, seed
        self.counts = SolverCounts()
        self._known: dict[tuple[int, Any], bool] = {}

    def describe(self) -> dict[str, Any]:
        s = self.settings
        completion = "the domain's fast completion, then " if offers(self.domain, "complete") else ""
        return {
            "method": f"{completion}a {s.policy} search (k={s.k}, penalty {s.reconsider_penalty}) with the "
            f"uniform sampler, at most {s.max_samples} sampled actions",
            "max_samples": s.max_samples,
            **asdict(self.counts),
        }

    def solvable(self, instance: Any, instance_seed: int, state: Any) -> bool:
        self.counts.questions += 1
        key = (instance_seed, state)
        if key not in self._known:
            t0 = time.perf_counter()
            self._known[key] = self._decide(instance, instance_seed, state)
            self.counts.seconds += time.perf_counter() - t0
        return self._known[key]

    def _decide(self, instance: Any, instance_seed: int, state: Any) -> bool:
        if self.domain.is_goal(instance, state):
            self.counts.by_goal += 1
            return True
        if self.domain.complete(instance, state) is not None:
            self.counts.by_completion += 1
            return True
        s = self.settings
        rng = np.random.default_rng([self.seed, instance_seed, zlib.crc32(repr(state).encode())])
        result = search(
            self.domain,
            instance,
            self.uniform,
            rng,
            k=s.k,
            policy=s.policy,
            budget=Budget(max_samples=s.max_samples),
            reconsider=True,
            reconsider_penalty=s.reconsider_penalty,
            start=state,
        )
        if result.success:
            self.counts.by_search += 1
            for node_id in result.path:
                self._known[(instance_seed, result.nodes[node_id].state)] = True
            return True
        self.counts.dead_ends += 1
        return False
