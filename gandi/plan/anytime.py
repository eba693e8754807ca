"""Success against what a search spent: the anytime curve of one evaluation in four units.

A trial records the sampled actions, arm checks, CPU seconds (the searching thread's) and
wall-clock seconds it spent, and on success the smallest count budget under which the same
search succeeds (``SearchStats.needed``). Under a count budget a search with a smaller budget is
the same search cut short, so the share of trials that needed at most b is exactly the success
rate a separate run at budget b would get (``tests/plan/test_anytime.py`` checks this). Seconds
depend on the machine, wall-clock seconds on its load too: their curves are what this run
measured. OMPL's Planner Arena plots success against time the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

from gandi.plan.search import Budget

UNITS = ("samples", "checks", "seconds", "wall_seconds")  # seconds: CPU seconds
TIMED_UNITS = ("seconds", "wall_seconds")
POINTS = 20  # budgets per curve


class SpentTrial(Protocol):
    @property
    def success(self) -> bool: ...
    @property
    def seconds(self) -> float: ...  # wall clock
    @property
    def cpu_seconds(self) -> float | None: ...  # None: recorded before searches kept it
    @property
    def sampled_actions(self) -> int: ...
    @property
    def checks(self) -> int: ...
    @property
    def needed(self) -> Any:  # Mapping[str, int]: "samples" | "checks" -> the smallest count budget that succeeds
        ...


def spent(trial: SpentTrial, unit: str) -> float:
    """What ``trial`` spent in ``unit`` (on success: the least budget it needed; in seconds, what
    it had spent when it found the goal)."""
    if unit == "seconds":
        return float("nan") if trial.cpu_seconds is None else trial.cpu_seconds
    if unit == "wall_seconds":
        return trial.seconds
    if trial.success:
        return trial.needed[unit]
    return trial.sampled_actions if unit == "samples" else trial.checks


def budget_limit(budget: Budget, unit: str) -> float | None:
    """The run's own limit in ``unit``, or None when it set none (seconds: on the budget's clock)."""
    cpu, wall = (budget.seconds, None) if budget.clock == "cpu" else (None, budget.seconds)
    return {"samples": budget.max_samples, "checks": budget.max_checks, "seconds": cpu, "wall_seconds": wall}[unit]


def budget_grid(limit: float, unit: str) -> list[float]:
    """``POINTS`` budgets up to ``limit``: whole counts, or seconds."""
    if unit in TIMED_UNITS:
        return [limit * i / POINTS for i in range(1, POINTS + 1)]
    return sorted({max(1, math.ceil(limit * i / POINTS)) for i in range(1, POINTS + 1)})


def success_by_budget(trials: Sequence[SpentTrial], budget: Budget) -> dict[str, list[list[float]]]:
    """Per unit, rows ``[budget, success rate]`` up to the run's budget in that unit (or, where
    it set none, up to the most any trial spent); none in CPU seconds for trials that lack them."""
    out: dict[str, list[list[float]]] = {}
    for unit in UNITS:
        if unit == "seconds" and any(t.cpu_seconds is None for t in trials):
            out[unit] = []
            continue
        limit = budget_limit(budget, unit) or max((spent(t, unit) for t in trials), default=0)
        if not trials or limit <= 0:
            out[unit] = []
            continue
        out[unit] = [
            [round(b, 6), sum(t.success and spent(t, unit) <= b for t in trials) / len(trials)]
            for b in budget_grid(limit, unit)
        ]
    return out
