"""A tiny planning domain with a known answer, for planner tests: walk along a line from 0 to
the goal interval [goal_low, goal_high] in steps a in [-1, 1]; a step is feasible only if
a >= min_step (so most uniform samples fail) and the walker stays within [-limit, limit]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gandi_tasks.base import DomainBase, Transition


@dataclass(frozen=True)
class LineInstance:
    goal_low: float
    goal_high: float


class LineDomain(DomainBase):
    name = "line"
    action_low = np.array([-1.0])
    action_high = np.array([1.0])
    context_shape = (1,)

    def __init__(self, min_step: float = 0.0, limit: float = 10.0, goal: tuple[float, float] = (3.0, 4.0)):
        self.min_step, self.limit, self.goal = min_step, limit, goal

    def instance(self, seed: int) -> LineInstance:
        return LineInstance(*self.goal)

    def initial_state(self, instance: LineInstance) -> float:
        return 0.0

    def is_goal(self, instance: LineInstance, state: float) -> bool:
        return instance.goal_low <= state <= instance.goal_high

    def step(self, instance: LineInstance, state: float, action: np.ndarray) -> Transition:
        a = float(action[0])
        if a < self.min_step:
            return Transition(None, "too_small")
        if abs(state + a) > self.limit:
            return Transition(None, "off_the_line")
        return Transition(state + a)

    def step_many(self, instance, state, actions):
        return [self.step(instance, state, a) for a in actions]

    def heuristic(self, instance: LineInstance, state: float) -> float:
        return max(instance.goal_low - state, 0.0, state - instance.goal_high)

    def context(self, instance: LineInstance, state: float) -> np.ndarray:
        return np.array([state])

    def omega(self, instance: LineInstance) -> np.ndarray:
        return np.array([instance.goal_low, instance.goal_high])


def line_experience(domain: LineDomain, seeds: range) -> list:
    """Episodes of the uniform sampler's searches on ``domain`` (400 samples each, k = 3), with
    every draw recorded; the failed searches leave none."""
    from gandi.plan.data import ActionScaler
    from gandi.plan.experience import Episode
    from gandi.plan.samplers import UniformSampler
    from gandi.plan.search import Budget, search

    uniform = UniformSampler(ActionScaler(domain.action_low, domain.action_high))
    episodes = []
    for seed in seeds:
        instance = domain.instance(seed)
        result = search(
            domain,
            instance,
            uniform,
            np.random.default_rng(seed),
            k=3,
            budget=Budget(max_samples=400),
            record_draws=True,
        )
        if result.success:
            episodes.append(Episode.from_search(seed, domain.omega(instance), np.zeros(1), result))
    return episodes
