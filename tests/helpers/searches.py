"""Counting a sampler's solved searches, as the planner tests compare samplers."""

from __future__ import annotations

from typing import Any

import numpy as np

from gandi.plan.search import Budget, search


def solved(domain: Any, sampler: Any, samples: int, seeds: range = range(60), **options: Any) -> int:
    """How many searches of the instances ``seeds`` (k = 3, planner stream 10,000 + seed, the
    planner's ``options`` otherwise) reach the goal within ``samples`` sampled actions."""
    return sum(
        search(
            domain,
            domain.instance(s),
            sampler,
            np.random.default_rng(10_000 + s),
            k=3,
            budget=Budget(max_samples=samples),
            **options,
        ).success
        for s in seeds
    )
