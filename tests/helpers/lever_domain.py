"""A tiny planning domain whose progress rests on the discrete choice: pull the right lever.

An action is ``[lever, strength]``: ``n_levers`` levers, strength in [0, 1]. Every action is
feasible. It moves one step on iff the lever is the instance's own (``good``, which the context
shows beside the step count) and the strength is at least 0.5; any other action leaves the
state where it was (a no-progress move). The goal is ``length`` steps on. A uniform action makes
progress with probability 1 / (2 n_levers); a scorer of the strength alone can double that at
best, one that also scores the lever can make nearly every action count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gandi.plan.data import ActionScaler
from gandi.plan.samplers import UniformChoice, UniformSampler
from gandi_tasks.base import DomainBase, Transition


@dataclass(frozen=True)
class LeverInstance:
    good: int


class LeverDomain(DomainBase):
    name = "lever"
    action_low = np.array([0.0])  # the continuous part: the strength
    action_high = np.array([1.0])
    context_shape = (2,)

    def __init__(self, n_levers: int = 4, length: int = 4):
        self.n_choices, self.length = n_levers, length

    def instance(self, seed: int) -> LeverInstance:
        return LeverInstance(int(np.random.default_rng(seed).integers(self.n_choices)))

    def initial_state(self, instance: LeverInstance) -> int:
        return 0

    def is_goal(self, instance: LeverInstance, state: int) -> bool:
        return state == self.length

    def step(self, instance: LeverInstance, state: int, action: np.ndarray) -> Transition:
        pulled = int(action[0]) == instance.good and float(action[1]) >= 0.5
        return Transition(state + 1 if pulled else state)

    def step_many(self, instance, state, actions):
        return [self.step(instance, state, a) for a in actions]

    def heuristic(self, instance: LeverInstance, state: int) -> float:
        return float(self.length - state)

    def context(self, instance: LeverInstance, state: int) -> np.ndarray:
        return np.array([float(state), float(instance.good)])

    def uniform_sampler(self) -> UniformChoice:
        return UniformChoice(UniformSampler(ActionScaler(self.action_low, self.action_high)), self.n_choices)

    def omega(self, instance: LeverInstance) -> np.ndarray:
        return np.array([float(instance.good)])


class RelationalLeverDomain(LeverDomain):
    """The lever domain declaring a relational view of its whole action: which lever was pulled
    relative to the good one (0: the good one), and the strength."""

    def choice_view(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.stack([actions[:, 0] - contexts[:, 1], actions[:, 1]], axis=1)

    def choice_view_box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([1.0 - self.n_choices, 0.0]), np.array([self.n_choices - 1.0, 1.0])
