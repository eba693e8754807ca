"""gandi.diagnose.measure: dead ends, failure anatomy and budgets measured on a domain whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.dead_end_domain import DeadEndDomain

from gandi.config.groups import DiagnoseSettings
from gandi.diagnose.measure import measure
from gandi.diagnose.table import format_table
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings

DOMAIN = DeadEndDomain(length=4, trap_below=0.6)  # 60% of uniform actions are dead ends at every depth


def _settings(**kw) -> DiagnoseSettings:
    base = dict(
        instances=20,
        seed_start=0,
        budgets=[50, 100, 200, 400],
        draws_per_state=30,
        classify_per_state=8,
        max_depth=10,
        solver_samples=300,
        checkpoint=None,
    )
    return DiagnoseSettings(**{**base, **kw})


def _measure(policy: str, penalty: float, **kw) -> dict:
    planner = PlannerSettings(policy, 3, True, penalty, Budget(max_samples=200))
    return measure(DOMAIN, DOMAIN.instance, planner, _settings(**kw), {}, run_seed=0)


@pytest.fixture(scope="module")
def backtracking() -> dict:
    return _measure("dfs", 1.0)


def test_dead_end_fraction_by_depth_matches_the_trap_probability(backtracking):
    fractions = backtracking["dead_end_fraction_by_depth"]
    assert len(fractions) == DOMAIN.length  # a rollout through live states reaches the goal at depth 4
    assert all(abs(f - 0.6) < 0.15 for f in fractions)
    assert all(f == 1.0 for f in backtracking["uniform_feasible_fraction_by_depth"])  # every action is feasible
    solver = backtracking["solver"]
    assert solver["dead_ends"] > 0 and solver["by_search"] > 0 and "300 sampled actions" in solver["method"]


def test_strict_depth_first_failures_are_spent_below_dead_ends():
    strict = _measure("dfs_strict", 0.0)
    assert strict["failed_searches"] >= 15
    assert strict["failed_budget_below_dead_ends"] > 0.9
    shares = [
        strict[k]
        for k in ("failed_budget_below_dead_ends", "failed_budget_infeasible_at_live", "failed_budget_feasible_at_live")
    ]
    assert sum(shares) == pytest.approx(1.0)


def test_backtracking_solves_more_and_keeps_more_off_target_data(backtracking):
    strict = _measure("dfs_strict", 0.0)
    assert backtracking["uniform_success_rate"] >= strict["uniform_success_rate"] + 0.5
    assert backtracking["off_on_ratio"] > 1.0 and backtracking["n_on"] == 4 * round(
        20 * backtracking["uniform_success_rate"]
    )
    assert backtracking["uniform_ci95"][0] <= backtracking["uniform_success_rate"] <= backtracking["uniform_ci95"][1]


def test_success_by_budget_agrees_with_searches_at_each_budget(backtracking):
    by_budget = {r["max_samples"]: r["rate"] for r in backtracking["uniform_success_by_budget"]}
    assert by_budget[200] == backtracking["uniform_success_rate"]  # the configured budget, searched directly
    rates = [by_budget[b] for b in sorted(by_budget)]
    assert rates == sorted(rates)
    uniform = domain_uniform_sampler(DOMAIN)
    for b in (50, 100):  # searched directly at that budget, with the evaluation's rng seeding
        planner = PlannerSettings("dfs", 3, True, 1.0, Budget(max_samples=b))
        solved = sum(
            planner.plan(DOMAIN, DOMAIN.instance(s), uniform, np.random.default_rng([0, s])).success for s in range(20)
        )
        assert by_budget[b] == solved / 20


def test_measurements_are_deterministic(backtracking):
    again = _measure("dfs", 1.0)
    assert {k: v for k, v in again.items() if k not in ("seconds", "solver")} == {
        k: v for k, v in backtracking.items() if k not in ("seconds", "solver")
    }


def test_a_learned_sampler_that_avoids_traps_is_reported_beside_uniform():
    class AvoidsTraps:
        def sample(self, context, k, rng):
            return rng.uniform(0.6, 1.0, size=(k, 1))

    planner = PlannerSettings("dfs", 3, True, 1.0, Budget(max_samples=200))
    out = measure(DOMAIN, DOMAIN.instance, planner, _settings(instances=5), {"oracle": AvoidsTraps}, run_seed=0)
    assert out["learned"]["model"] == "oracle" and out["learned"]["success_rate"] == 1.0
    assert all(r["dead_end_fraction"] == 0.0 for r in out["by_depth"]["oracle"])
    assert set(out["no_progress_by_depth"]) == {"uniform", "oracle"}
    assert out["no_progress_by_depth"]["oracle"] == [r["no_progress_fraction"] for r in out["by_depth"]["oracle"]]
    assert "oracle" in format_table(out) and "uniform success by budget" in format_table(out)


def test_the_solver_backtracks_even_when_the_planner_does_not():
    from gandi.diagnose.settings import solver_settings

    strict = solver_settings(PlannerSettings("dfs_strict", 3, True, 0.0, Budget(max_samples=10)), 500)
    assert (strict.policy, strict.reconsider_penalty, strict.max_samples) == ("dfs", 1.0, 500)
    bfs = solver_settings(PlannerSettings("bfs", 3, True, 0.0, Budget(max_samples=10)), 500)
    assert bfs.policy == "bfs"
    out = _measure("dfs_strict", 0.0, instances=5)
    assert "a dfs search (k=3, penalty 1.0)" in out["solver"]["method"]


def test_uniform_numbers_do_not_move_when_a_learned_sampler_is_measured_beside_them():
    class AvoidsTraps:
        def sample(self, context, k, rng):
            return rng.uniform(0.6, 1.0, size=(k, 1))

    planner = PlannerSettings("dfs", 3, True, 1.0, Budget(max_samples=200))
    alone = measure(DOMAIN, DOMAIN.instance, planner, _settings(instances=8), {}, run_seed=0)
    beside = measure(DOMAIN, DOMAIN.instance, planner, _settings(instances=8), {"oracle": AvoidsTraps}, run_seed=0)
    assert alone["by_depth"]["uniform"] == beside["by_depth"]["uniform"]
    assert alone["uniform_success_by_budget"] == beside["uniform_success_by_budget"]


def test_the_ranking_gives_each_scores_auc_for_feasible_and_for_live_draws():
    from gandi.diagnose.anatomy import Ranking

    class AvoidsTraps:  # scores the action itself: the higher, the further from a trap
        def __call__(self, context, actions):
            return {"perfect": actions[:, 0], "flat": np.ones(len(actions))}

    planner = PlannerSettings("dfs", 3, True, 1.0, Budget(max_samples=200))
    out = measure(DOMAIN, DOMAIN.instance, planner, _settings(instances=5), {}, run_seed=0, rank=AvoidsTraps())
    ranking = out["ranking"]
    assert ranking["judged"] > 50 and ranking["perfect"]["live_auc"] == 1.0 and ranking["flat"]["live_auc"] == 0.5
    assert ranking["perfect"]["feasible_auc"] is None  # every action is feasible at a live state here
    assert len(ranking["perfect"]["live_auc_by_depth"]) == len(out["by_depth"]["uniform"])
    assert "perfect feasible –, live 1.00" in format_table(out)
    rows = Ranking()
    rows.add(
        0, {"p": np.array([0.9, 0.1, 0.8, 0.2])}, [True, False, True, False], [True]
    )  # the second feasible not judged
    assert rows.to_dict()["p"]["feasible_auc"] == 1.0 and rows.to_dict()["judged"] == 1
