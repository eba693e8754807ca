"""A tiny planning domain with known dead ends, for backtracking and diagnostics tests.

Take ``length`` steps with actions a in [0, 1]. A step with a >= ``trap_below`` moves one step
on; a smaller one falls into a trap, a state from which every action is infeasible: a dead end.
The goal is ``length`` steps on without a trap. A uniform action is a dead end with probability
``trap_below``; a search that never leaves a stuck node fails whenever it descends into a trap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gandi_tasks.base import DomainBase, Transition

State = tuple[int, bool]  # (steps taken, trapped)


@dataclass(frozen=True)
class CorridorInstance:
    length: int


class DeadEndDomain(DomainBase):
    name = "dead_end"
    action_low = np.array([0.0])
    action_high = np.array([1.0])
    context_shape = (1,)

    def __init__(self, length: int = 3, trap_below: float = 0.6):
        self.length, self.trap_below = length, trap_below

    def instance(self, seed: int) -> CorridorInstance:
        return CorridorInstance(self.length)

    def initial_state(self, instance: CorridorInstance) -> State:
        return (0, False)

    def is_goal(self, instance: CorridorInstance, state: State) -> bool:
        return state == (instance.length, False)

    def step(self, instance: CorridorInstance, state: State, action: np.ndarray) -> Transition:
        steps, trapped = state
        if trapped:
            return Transition(None, "trapped")
        return Transition((steps + 1, bool(float(action[0]) < self.trap_below)))

    def step_many(self, instance, state, actions):
        return [self.step(instance, state, a) for a in actions]

    def heuristic(self, instance: CorridorInstance, state: State) -> float:
        return float(instance.length - state[0])

    def context(self, instance: CorridorInstance, state: State) -> np.ndarray:
        return np.array([float(instance.length)])

    def omega(self, instance: CorridorInstance) -> np.ndarray:
        return np.array([float(instance.length)])
