"""The smallest planning domain, and the template for a new one: a corridor of 3 to 5 steps
with actions in [0, 1], where an action below ``trap_below`` falls into a trap, a dead end.
No pybullet: it plans in microseconds, so the tests run the whole pipeline on it.

A domain is this module plus its conf/domain/ file (conf/domain/corridor.yaml): the class (the
methods of ``gandi_tasks.base.PlanningDomain``; ``DomainBase`` gives the optional ones their
defaults), the dataclass of its config keys with their roles, the builder from its config, and
its spec, registered once (``gandi_tasks.spec``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gandi.core.declare import Range, Role, metadata
from gandi_tasks.base import DomainBase, Transition
from gandi_tasks.spec import MISSING, DomainSpec, register


@dataclass(frozen=True)
class Corridor:
    seed: int
    length: int


class CorridorDomain(DomainBase):
    name = "corridor"
    action_low, action_high = np.array([0.0]), np.array([1.0])
    context_shape = (1,)

    def __init__(self, trap_below: float = 0.6):
        if not 0.0 <= trap_below < 1.0:
            raise ValueError(f"trap_below: must lie in [0, 1) (got {trap_below})")
        self.trap_below = trap_below

    def instance(self, seed: int) -> Corridor:
        return Corridor(seed, 3 + seed % 3)

    def initial_state(self, instance: Corridor) -> tuple[int, bool]:
        return (0, False)  # (steps taken, trapped)

    def is_goal(self, instance: Corridor, state: tuple[int, bool]) -> bool:
        return state == (instance.length, False)

    def step(self, instance: Corridor, state: tuple[int, bool], action: np.ndarray) -> Transition:
        if state[1]:
            return Transition(None, "trapped")
        return Transition((state[0] + 1, bool(action[0] < self.trap_below)))

    def step_many(self, instance: Corridor, state: tuple[int, bool], actions: np.ndarray) -> list[Transition]:
        return [self.step(instance, state, a) for a in actions]

    def heuristic(self, instance: Corridor, state: tuple[int, bool]) -> float:
        return float(instance.length - state[0])

    def context(self, instance: Corridor, state: tuple[int, bool]) -> np.ndarray:
        return np.array([float(instance.length)], dtype=np.float32)

    def omega(self, instance: Corridor) -> np.ndarray:
        return np.array([float(instance.length)])

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> Corridor:  # lets the instance cache rebuild it
        return Corridor(seed, int(omega[0]))


@dataclass
class CorridorKeys:
    """The keys of conf/domain/corridor.yaml beside those every planned domain has."""

    trap_below: float = field(
        default=MISSING, metadata=metadata(Role.PROBLEM, range=Range(0.0, high=1.0, high_open=True))
    )


def from_config(domain_cfg: Mapping[str, Any]) -> CorridorDomain:
    return CorridorDomain(float(domain_cfg["trap_below"]))


SPEC = register(DomainSpec("corridor", from_config, presets={"corridor": CorridorKeys}))
