"""The diagnostics of one domain and planner, instance by instance (``Measurement.add``), then
assembled into the results that diagnostics.json holds (``Measurement.results``)."""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from typing import Any, cast

from gandi.config.groups import DiagnoseSettings
from gandi.core.rng import Streams
from gandi.diagnose.anatomy import (
    DepthCounts,
    Ranking,
    Scores,
    TreeAnatomy,
    add_failed_tree,
    rollout_depths,
    success_by_budget,
)
from gandi.diagnose.settings import solver_settings
from gandi.plan.samplers import Sampler, domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings
from gandi.plan.solvability import SolvabilityOracle
from gandi_tasks.base import PlanningDomain

log = logging.getLogger("gandi.diagnose")

# the uniform anatomy's keys that diagnostics.json holds at its top level
UNIFORM_KEYS = (
    "off_on_ratio",
    "n_on",
    "n_off",
    "mean_tree_size",
    "failed_searches",
    "failed_budget_below_dead_ends",
    "failed_budget_infeasible_at_live",
    "failed_budget_feasible_at_live",
    "failed_budget_no_progress_at_live",
)


class Measurement:
    """The counts of the uniform sampler and at most one learned one, over the instances added.

    ``learned`` maps at most one sampler name to a maker of fresh samplers (a fresh buffer per
    search, as in evaluation); ``rank`` scores uniform's draws at the rollout states (``Ranking``)."""

    def __init__(
        self,
        domain: PlanningDomain,
        planner: PlannerSettings,
        settings: DiagnoseSettings,
        learned: dict[str, Callable[[], Sampler]],
        run_seed: int,
        rank: Scores | None = None,
    ):
        if len(learned) > 1:
            raise ValueError("measure takes at most one learned sampler")
        self.domain, self.planner, self.settings, self.run_seed = domain, planner, settings, run_seed
        self.learned = list(learned)
        self.uniform = uniform = domain_uniform_sampler(domain)
        self.fresh: dict[str, Callable[[], Sampler]] = {"uniform": lambda: uniform, **learned}
        self.samplers = {name: make() for name, make in self.fresh.items()}  # for the rollouts
        self.oracle = SolvabilityOracle(
            domain, uniform, solver_settings(planner, settings.solver_samples), seed=run_seed
        )
        self.by_depth: dict[str, list[DepthCounts]] = {name: [] for name in self.fresh}
        self.anatomy = {name: TreeAnatomy() for name in self.fresh}
        self.samples_to_goal: list[int | None] = []
        self.budgets = settings.measured_budgets(
            cast(int, planner.budget.max_samples)
        )  # a count budget (diagnose_settings)
        self.longest = planner.with_budget(Budget(max_samples=self.budgets[-1]))
        self.rank, self.ranking = rank, Ranking()

    def add(self, seed: int, instance: Any) -> None:
        """Measure one instance: each sampler's search at the planner's budget, uniform's at the
        largest budget, and one uniform rollout with every sampler's draws judged along it."""
        domain, planner, streams = self.domain, self.planner, Streams(self.run_seed)
        live = functools.partial(self.oracle.solvable, instance, seed)
        for name, make in self.fresh.items():
            result = planner.plan(domain, instance, make(), streams.planner(seed))
            if result.success:
                self.anatomy[name].add_success(result)
            else:
                add_failed_tree(self.anatomy[name], result, planner.k, live)
        result = self.longest.plan(domain, instance, self.uniform, streams.planner(seed))
        self.samples_to_goal.append(result.stats.sampled_actions if result.success else None)
        rngs = {name: streams.rollout(seed, index) for index, name in enumerate(self.samplers)}
        s = self.settings
        rollout_depths(
            domain,
            instance,
            seed,
            self.samplers,
            self.oracle,
            s.max_depth,
            s.draws_per_state,
            s.classify_per_state,
            rngs,
            self.by_depth,
            self.rank,
            self.ranking,
        )

    def results(self) -> dict[str, Any]:
        """The measurements of the instances added (``gandi.diagnose``'s docstring names the keys)."""
        planner, settings, by_depth = self.planner, self.settings, self.by_depth
        uniform_anatomy = self.anatomy["uniform"].to_dict()
        uniform_depths = [c.to_dict() for c in by_depth["uniform"]]
        out: dict[str, Any] = {
            "domain": self.domain.name,
            "instances": settings.instances,
            "seed_start": settings.seed_start,
            "planner": {
                "policy": planner.policy,
                "k": planner.k,
                "reconsider_penalty": planner.reconsider_penalty,
                "max_samples": planner.budget.max_samples,
            },
            "solver": self.oracle.describe(),
            "dead_end_fraction_by_depth": [c["dead_end_fraction"] for c in uniform_depths],
            "no_progress_fraction_by_depth": [c["no_progress_fraction"] for c in uniform_depths],
            "uniform_feasible_fraction_by_depth": [c["feasible_fraction"] for c in uniform_depths],
            "by_depth": {name: [c.to_dict() for c in per_depth] for name, per_depth in by_depth.items()},
            "no_progress_by_depth": {
                name: [c.to_dict()["no_progress_fraction"] for c in per_depth] for name, per_depth in by_depth.items()
            },
            "uniform_success_by_budget": success_by_budget(self.samples_to_goal, self.budgets, planner.k),
            "uniform_success_rate": uniform_anatomy["success_rate"],
            "uniform_ci95": uniform_anatomy["ci95"],
            "uniform_instances": settings.instances,
            **{key: uniform_anatomy[key] for key in UNIFORM_KEYS},
            "settings": {
                "draws_per_state": settings.draws_per_state,
                "classify_per_state": settings.classify_per_state,
                "max_depth": settings.max_depth,
                "budgets": list(self.budgets),
            },
        }
        for name in self.learned:
            out["learned"] = {"model": name, **self.anatomy[name].to_dict()}
        if self.rank is not None:
            out["ranking"] = self.ranking.to_dict()
        return out


def measure(
    domain: PlanningDomain,
    make_instance: Callable[[int], Any],
    planner: PlannerSettings,
    settings: DiagnoseSettings,
    learned: dict[str, Callable[[], Sampler]],
    run_seed: int,
    rank: Scores | None = None,
) -> dict[str, Any]:
    """The measurements on ``settings.instances`` instances from ``settings.seed_start``
    (``Measurement``), logging progress after each."""
    measurement = Measurement(domain, planner, settings, learned, run_seed, rank)
    t0 = time.perf_counter()
    for i, seed in enumerate(range(settings.seed_start, settings.seed_start + settings.instances)):
        measurement.add(seed, make_instance(seed))
        log.info(
            "diagnose: %d/%d instances, uniform solved %d, %d solver questions (%d dead ends), %.1f s/instance",
            i + 1,
            settings.instances,
            measurement.anatomy["uniform"].successes,
            measurement.oracle.counts.questions,
            measurement.oracle.counts.dead_ends,
            (time.perf_counter() - t0) / (i + 1),
        )
    out = measurement.results()
    out["seconds"] = round(time.perf_counter() - t0, 2)
    return out
