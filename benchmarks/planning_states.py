"""Random planning states for the domain benchmarks (imported by the scripts beside it)."""

from __future__ import annotations

from typing import Any

import numpy as np

from gandi.plan.samplers import domain_uniform_sampler


def random_states(domain: Any, count: int, batch: int, rng: np.random.Generator) -> list[tuple[Any, Any]]:
    """(instance, state) for instances 0..count-1, each state reached by placing a random number
    of objects (fewer than the instance needs) at the first feasible of ``batch`` actions drawn
    from the domain's uninformed sampler."""
    sampler = domain_uniform_sampler(domain)
    states = []
    for seed in range(count):
        instance = domain.instance(seed)
        state = domain.initial_state(instance)
        for _ in range(rng.integers(0, int(domain.heuristic(instance, state)))):
            actions = sampler.sample(domain.context(instance, state), batch, rng)
            feasible = [t.state for t in domain.step_many(instance, state, actions) if t.feasible]
            if not feasible:
                break
            state = feasible[0]
        states.append((instance, state))
    return states
