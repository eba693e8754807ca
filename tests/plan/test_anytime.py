"""Success against cost (gandi/plan/anytime.py): one evaluation's curve in sampled actions equals
separate runs at the smaller budgets, and a trial's arm checks include a sampler's own."""

from __future__ import annotations

import numpy as np
import pytest

import gandi_tasks.side_grasp as side_grasp
from gandi.evaluate.trials import Trial
from gandi.plan.anytime import success_by_budget
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings
from gandi_tasks.bin_packing import BinPacking
from gandi_tasks.stow import Stow

SEEDS = range(1_000_000, 1_000_006)


@pytest.fixture(scope="module")
def bin_packing():
    domain = BinPacking()
    return domain, [domain.instance(s) for s in SEEDS]


def trials_at(domain, instances, budget: Budget) -> list[Trial]:
    planner = PlannerSettings("dfs", 3, True, 0.5, budget)
    return [
        Trial.from_search(
            i, planner.plan(domain, instance, domain_uniform_sampler(domain), np.random.default_rng([7, i]))
        )
        for i, instance in enumerate(instances)
    ]


def test_the_sampled_action_curve_of_one_run_equals_runs_at_the_smaller_budgets(bin_packing):
    domain, instances = bin_packing
    full = trials_at(domain, instances, Budget(max_samples=600))
    curve = success_by_budget(full, Budget(max_samples=600))
    assert [b for b, _ in curve["samples"]][-1] == 600 and len(curve["samples"]) == 20
    assert curve["samples"][-1][1] == np.mean([t.success for t in full])
    assert 0 < curve["samples"][-1][1]  # something to compare: some searches succeed
    rising = [rate for _, rate in curve["samples"]]
    assert rising == sorted(rising) and rising[0] < rising[-1]
    for budget, rate in curve["samples"][2::6]:
        alone = trials_at(domain, instances, Budget(max_samples=int(budget)))
        assert rate == np.mean([t.success for t in alone]), budget
    # the checks curve runs to the most checks a trial made, and holds for runs capped in checks
    assert curve["checks"][-1] == [
        max(t.needed["checks"] if t.success else t.checks for t in full),
        curve["samples"][-1][1],
    ]
    for budget, rate in curve["checks"][3::8]:
        alone = trials_at(domain, instances, Budget(max_samples=600, max_checks=int(budget)))
        assert rate == np.mean([t.success for t in alone]), budget
        assert all(t.checks <= budget + 3 for t in alone)  # at most one arm check per sampled action


def test_a_check_budget_stops_the_search(bin_packing):
    domain, instances = bin_packing
    planner = PlannerSettings("dfs", 3, True, 0.5, Budget(max_checks=10))
    result = planner.plan(domain, instances[0], domain_uniform_sampler(domain), np.random.default_rng(0))
    assert result.stats.stop == "max_checks" and 10 <= result.stats.checks <= 12


def test_a_trials_arm_checks_count_every_ik_call_stows_base_search_included(monkeypatch):
    """Stow's uniform sampler searches up to 50 bases per action, one arm check each: the trial
    is charged all of them, as many as the IK was called. The recorded draws keep each one's own:
    one for an action that passed the arm check or collided, none for one the cheap checks
    refused; the rest are the sampler's."""
    ik_calls = []
    real = side_grasp.analytic_solutions

    def counted(*args, **kwargs):
        ik_calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(side_grasp, "analytic_solutions", counted)
    domain = Stow()
    instance = domain.instance(1_000_000)
    sampler = domain_uniform_sampler(domain)
    planner = PlannerSettings("dfs", 3, True, 0.5, Budget(max_samples=12))
    ik_calls.clear()  # making the instance checked placements too
    result = planner.plan(domain, instance, sampler, np.random.default_rng(0), record_draws=True)
    trial = Trial.from_search(0, result)
    assert trial.checks == len(ik_calls) > trial.sampled_actions
    assert sampler.searched > 0  # the sampler's base search ran and was charged
    assert result.draws is not None
    own = [c for per in result.draws.action_checks for c in per]
    outcomes = [o for per in result.draws.outcomes for o in per]
    for checks, outcome in zip(own, outcomes, strict=True):
        if outcome in ("", "arm_collision"):
            assert checks == 1, (own, outcomes)
        elif outcome != "no_ik":  # a base out of the seed table's reach fails with no arm check
            assert checks == 0, (own, outcomes)  # the cheap checks refused it
    assert 0 < sum(own) < sum(result.draws.checks) == trial.checks
