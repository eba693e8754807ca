"""gandi.diagnose: dead ends, failure anatomy and budgets measured on a domain whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.dead_end_domain import DeadEndDomain

from gandi.diagnose.anatomy import success_by_budget
from gandi.diagnose.measure import measure
from gandi.diagnose.settings import DiagnoseSettings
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


def test_success_by_budget_counts_the_last_expansion():
    rows = success_by_budget([3, 9, None, 10], [1, 7, 8, 100], k=3)
    assert [r["successes"] for r in rows] == [1, 2, 3, 3]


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


def test_the_cli_diagnoses_bin_packing_with_a_learned_sampler(tmp_path, compose_cfg):
    """Hydra composes and launches gandi.diagnose; pybullet checks every placement; a GAN
    checkpoint trained by gandi.main's job (in this process: the command line under test is
    diagnose's) is diagnosed beside the uniform sampler. A second diagnosis into the same folder
    is refused (in this process; the one-line error of the command: tests/run/test_one_line_errors.py)."""
    import json

    from helpers.cli import ROOT, run_module

    from gandi.core.errors import ConfigError
    from gandi.diagnose.job import run as diagnose
    from gandi.run.job import run

    cache = f"collect.cache_dir={tmp_path / 'cache'}"
    trained = compose_cfg(
        cache,
        "model=gan",
        "train.episodes=2",
        "train.max_epochs=1",
        "eval.repetitions=1",
        "eval.select_trials=1",
        "eval.compare_uniform=false",
        "train.histograms=false",
    )
    run(trained, tmp_path / "train")
    checkpoint = next((tmp_path / "train" / "checkpoints").glob("epoch_*.pt"))
    run_module(
        "gandi.diagnose",
        f"hydra.run.dir={tmp_path / 'diag'}",
        cache,
        "model=gan",
        f"diagnose.checkpoint={checkpoint}",
        "diagnose.instances=2",
        "diagnose.max_depth=2",
        "diagnose.budgets=[100,500]",
        "planner.budget.max_samples=200",
        cwd=ROOT,
    )
    out = json.loads((tmp_path / "diag" / "diagnostics.json").read_text())
    for key in (
        "dead_end_fraction_by_depth",
        "uniform_success_by_budget",
        "failed_budget_below_dead_ends",
        "failed_budget_infeasible_at_live",
        "off_on_ratio",
        "mean_tree_size",
        "uniform_success_rate",
        "uniform_instances",
        "solver",
        "learned",
        "by_depth",
    ):
        assert key in out, key
    assert out["uniform_instances"] == 2 and len(out["dead_end_fraction_by_depth"]) <= 2
    assert [r["max_samples"] for r in out["uniform_success_by_budget"]] == [100, 200, 500]
    assert out["learned"]["model"] == "gan" and out["learned"]["instances"] == 2
    assert set(out["by_depth"]) == {"uniform", "gan"}
    assert "uniform success by budget" in (tmp_path / "diag" / "diagnose.log").read_text()
    assert (tmp_path / "diag" / "diagnostics.png").stat().st_size > 10_000
    with pytest.raises(ConfigError, match="diagnostics.json: exists"):  # the same folder again, in this process
        diagnose(compose_cfg(cache, "diagnose.instances=2"), tmp_path / "diag")


@pytest.mark.parametrize(
    "override, key",
    [
        ("diagnose.instances=0", "diagnose.instances"),
        ("diagnose.budgets=[100,-1]", "diagnose.budgets"),
        ("diagnose.checkpoint=/no/such/epoch_001.pt", "diagnose.checkpoint"),
        ("planner.budget.max_samples=null", "planner.budget.max_samples"),
        ("domain=toy_gmm", "domain.name"),
    ],
)
def test_bad_diagnose_settings_name_the_key(compose_cfg, override, key):
    from gandi.core.errors import ConfigError
    from gandi.diagnose.settings import diagnose_settings

    overrides = [override] if override.startswith("domain=") else ["domain=bin_packing", override]
    if "max_samples=null" in override:
        overrides.append("planner.budget.max_expansions=100")
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        diagnose_settings(compose_cfg(*overrides))


def test_the_depth_first_planners_compose(compose_cfg):
    assert compose_cfg("domain=bin_packing").planner.reconsider_penalty == 0.5  # the domain's calibration
    stow = compose_cfg("domain=stow").planner
    assert (stow.reconsider_penalty, stow.budget.max_samples) == (0.5, 1800)
    assert compose_cfg("domain=reconfiguration", "planner=dfs").planner.reconsider_penalty == 1.0  # no calibration
    strict = compose_cfg("domain=bin_packing_wide", "planner=dfs_strict").planner
    assert (strict.policy, strict.budget.max_samples) == ("dfs_strict", 35)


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


@pytest.mark.parametrize("domain, extra", [("stow", []), ("reconfiguration", ["planner=bfs"])])
def test_the_cli_diagnoses_stow_and_reconfiguration_with_the_dead_end_keys(tmp_path, domain, extra):
    """Hydra launches gandi.diagnose on the two other robot domains (pybullet checking every
    action); diagnostics.json has the dead-end issue's keys and the no-progress shares."""
    import json

    from helpers.cli import ROOT, run_module

    run_module(
        "gandi.diagnose",
        f"hydra.run.dir={tmp_path}",
        f"domain={domain}",
        *extra,
        "diagnose.instances=1",
        "diagnose.max_depth=2",
        "diagnose.draws_per_state=6",
        "diagnose.classify_per_state=2",
        "diagnose.solver_samples=60",
        "diagnose.budgets=[30,60]",
        "planner.budget.max_samples=60",
        f"collect.cache_dir={tmp_path / 'cache'}",
        cwd=ROOT,
    )
    out = json.loads((tmp_path / "diagnostics.json").read_text())
    for key in (
        "dead_end_fraction_by_depth",
        "uniform_success_by_budget",
        "failed_budget_below_dead_ends",
        "failed_budget_infeasible_at_live",
        "off_on_ratio",
        "mean_tree_size",
        "uniform_success_rate",
        "solver",
        "by_depth",
        "no_progress_by_depth",
    ):
        assert key in out, key
    assert out["domain"] == domain and out["uniform_instances"] == 1
    assert [r["max_samples"] for r in out["uniform_success_by_budget"]] == [30, 60]
    assert 1 <= len(out["no_progress_by_depth"]["uniform"]) <= 2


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
