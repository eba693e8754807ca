"""Algorithm 1 on a domain whose answer is known."""

from __future__ import annotations

import time

import numpy as np
import pytest
from helpers.dead_end_domain import DeadEndDomain
from helpers.line_domain import LineDomain

from gandi.core.errors import ConfigError
from gandi.plan.data import ActionScaler
from gandi.plan.experience import Episode
from gandi.plan.samplers import UniformSampler
from gandi.plan.search import FEASIBLE, QUEUE_POLICIES, Budget, search

UNIFORM = UniformSampler(ActionScaler(np.array([-1.0]), np.array([1.0])))


def _search(domain, seed=0, **kw):
    kw.setdefault("budget", Budget(max_samples=20_000))
    if kw.get("policy") == "astar":
        kw.setdefault("reconsider_penalty", 1.0)
    return search(domain, domain.instance(seed), UNIFORM, np.random.default_rng(seed), **kw)


@pytest.mark.parametrize("policy", sorted(QUEUE_POLICIES))
def test_every_queue_policy_reaches_the_goal(policy):
    domain = LineDomain(min_step=0.0)
    result = _search(domain, policy=policy)
    assert result.success and result.stats.stop == "goal"
    x = sum(float(a[0]) for a in result.plan)
    assert 3.0 <= x <= 4.0 and all(a[0] >= 0 for a in result.plan)
    assert result.nodes[result.goal].state == pytest.approx(x)


def test_breadth_first_expands_shallow_nodes_first():
    result = _search(LineDomain(min_step=0.0), policy="bfs", k=3)
    assert result.success
    # FIFO: the goal is found before any node deeper than it is expanded
    goal_depth = result.nodes[result.goal].depth
    assert all(n.expansions == 0 for n in result.nodes if n.depth >= goal_depth)


def test_astar_without_a_reconsideration_penalty_is_stuck_at_the_root():
    result = _search(
        LineDomain(min_step=0.0), policy="astar", reconsider_penalty=0.0, budget=Budget(max_expansions=200)
    )
    assert not result.success and result.nodes[0].expansions == 200


def test_reconsideration_rescues_a_search_that_would_empty_its_queue():
    domain = LineDomain(min_step=0.9)  # 5% of uniform samples are feasible
    without = [_search(domain, seed=s, reconsider=False, budget=Budget(max_samples=5000)) for s in range(5)]
    with_ = [_search(domain, seed=s, reconsider=True, budget=Budget(max_samples=5000)) for s in range(5)]
    assert all(not r.success and r.stats.stop == "empty_queue" for r in without)
    assert all(r.success for r in with_)


def test_the_default_depth_first_search_backtracks_out_of_dead_ends():
    """Trap actions (60% of uniform ones) are dead ends: strict DFS re-expands a trap for ever,
    the default DFS (penalty 1 per expansion) falls back to shallower nodes and finds the goal."""
    domain = DeadEndDomain(length=3, trap_below=0.6)
    budget = Budget(max_samples=600)
    backtracking = [_search(domain, seed=s, policy="dfs", reconsider_penalty=1.0, budget=budget) for s in range(20)]
    strict = [_search(domain, seed=s, policy="dfs_strict", budget=budget) for s in range(20)]
    assert all(r.success for r in backtracking)
    assert sum(r.success for r in strict) <= 5  # P(no trap on the way down) = 0.4 ** 3
    stuck = [r for r in strict if not r.success]
    assert all(max(n.expansions for n in r.nodes) >= 190 for r in stuck)  # one trap took the whole budget
    # a backtracking tree keeps the trapped siblings it gave up on: off-target data
    assert np.mean([len(r.nodes) - len(r.path) for r in backtracking]) > 2 * 3


def test_dfs_with_penalty_zero_is_strict():
    domain = DeadEndDomain()
    for s in range(5):
        a = _search(domain, seed=s, policy="dfs", reconsider_penalty=0.0, budget=Budget(max_samples=120))
        b = _search(domain, seed=s, policy="dfs_strict", budget=Budget(max_samples=120))
        assert [n.state for n in a.nodes] == [n.state for n in b.nodes]


def test_search_can_start_from_a_given_state():
    domain = DeadEndDomain(length=3)
    trapped = _search(domain, policy="dfs", reconsider_penalty=1.0, start=(1, True), budget=Budget(max_samples=60))
    assert not trapped.success and trapped.nodes[0].state == (1, True) and len(trapped.nodes) == 1
    live = _search(domain, policy="dfs", reconsider_penalty=1.0, start=(2, False), budget=Budget(max_samples=300))
    assert live.success and live.nodes[live.goal].depth == 1


def test_the_planner_imports_no_torch():
    """gandi.plan.search (the planner, its settings and the Sampler protocol) runs without torch."""
    import subprocess
    import sys

    code = "import sys, gandi.plan.search; assert 'torch' not in sys.modules, 'torch was imported'"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_planner_settings_are_checked_when_built():
    from gandi.plan.search import PlannerSettings

    with pytest.raises(ConfigError, match="planner.policy"):
        PlannerSettings("best_first", 3, True, 0.0, Budget(max_samples=10))
    with pytest.raises(ConfigError, match="planner.k"):
        PlannerSettings("dfs", 0, True, 0.0, Budget(max_samples=10))
    settings = PlannerSettings.from_config(
        {
            "policy": "bfs",
            "k": 2,
            "reconsider": True,
            "reconsider_penalty": 0,
            "budget": {"seconds": None, "max_samples": 50, "max_expansions": None},
        }
    )
    assert settings.with_budget(Budget(seconds=1.0)).budget == Budget(seconds=1.0) and settings.k == 2


def test_labels_are_exactly_the_solution_path_and_the_rest():
    result = _search(LineDomain(min_step=0.0), policy="dfs")
    episode = Episode.from_search(0, np.zeros(2), 0.0, result)
    np.testing.assert_array_equal(episode.on_actions, np.stack(result.plan))
    path = result.path
    np.testing.assert_array_equal(episode.on_contexts[:, 0], [result.nodes[i].state for i in path[:-1]])
    off_ids = [n.id for n in result.nodes[1:] if n.id not in set(path)]
    np.testing.assert_array_equal(episode.off_actions, np.stack([result.nodes[i].action for i in off_ids]))
    assert len(episode.on_actions) + len(episode.off_actions) == len(result.nodes) - 1
    assert len(episode.off_actions) > 0


def test_the_search_records_every_draw_the_tree_drops_the_infeasible_ones():
    result = _search(LineDomain(min_step=0.9), budget=Budget(max_samples=300), k=3, record_draws=True)
    draws = result.draws
    assert draws is not None and _search(LineDomain(min_step=0.9), budget=Budget(max_samples=300)).draws is None
    assert draws.n_draws == result.stats.sampled_actions == 3 * result.stats.expansions
    outcomes = [o for per_expansion in draws.outcomes for o in per_expansion]
    assert outcomes.count(FEASIBLE) == len(result.nodes) - 1 and outcomes.count("too_small") > 0
    assert sum(draws.checks) == result.stats.checks
    assert [len(c) for c in draws.action_checks] == [3] * result.stats.expansions  # the line makes no arm check
    episode = Episode.from_search(0, np.zeros(2), 0.0, result)
    d = episode.draws
    assert d is not None and len(d) == draws.n_draws and d.reasons == [FEASIBLE, "too_small"]
    feasible = np.sort(d.actions[d.feasible, 0])
    np.testing.assert_array_equal(feasible, np.sort([n.action[0] for n in result.nodes[1:]]))  # the tree's edges
    assert np.all(d.actions[~d.feasible, 0] < 0.9)  # LineDomain refuses steps below min_step
    np.testing.assert_array_equal(
        d.contexts[d.expansion][:, 0], [result.nodes[i].state for i in np.repeat(draws.nodes, 3)]
    )


def test_same_seed_and_count_budget_give_an_identical_search():
    domain = LineDomain(min_step=0.5)
    a, b = (
        _search(domain, seed=4, budget=Budget(max_samples=300)),
        _search(domain, seed=4, budget=Budget(max_samples=300)),
    )
    assert [n.state for n in a.nodes] == [n.state for n in b.nodes]
    clocks = {"seconds": 0, "cpu_seconds": 0, "sampler_seconds": 0, "transition_seconds": 0}
    assert a.stats.to_dict() | clocks == b.stats.to_dict() | clocks


@pytest.mark.parametrize(
    "budget, stop",
    [
        (Budget(max_samples=30), "max_samples"),
        (Budget(max_expansions=7), "max_expansions"),
        (Budget(seconds=0.05), "seconds"),
    ],
)
def test_budgets_end_the_search_as_a_failure(budget, stop):
    domain = LineDomain(min_step=0.0, goal=(1e6, 1e6 + 1), limit=1e9)  # unreachable in time
    result = _search(domain, budget=budget, k=3)
    assert not result.success and result.stats.stop == stop and result.plan == []
    if stop == "max_samples":
        assert result.stats.sampled_actions == 30
    if stop == "max_expansions":
        assert result.stats.expansions == 7


def test_infeasible_samples_are_counted_by_reason():
    result = _search(LineDomain(min_step=0.9), budget=Budget(max_samples=300))
    reasons = result.stats.infeasible
    assert set(reasons) == {"too_small"}
    feasible = len(result.nodes) - 1
    assert reasons["too_small"] + feasible == result.stats.sampled_actions


def test_bad_planner_settings_are_named():
    with pytest.raises(ConfigError, match="planner.policy"):
        _search(LineDomain(), policy="best_first")
    with pytest.raises(ConfigError, match="planner.budget"):
        Budget()
    with pytest.raises(ConfigError, match="planner.k"):
        _search(LineDomain(), k=0)


def test_a_domain_may_bring_its_own_uninformed_sampler():
    from gandi.plan.samplers import UniformSampler, domain_uniform_sampler

    class Forward:
        def sample(self, context, k, rng):
            return rng.uniform(0.5, 1.0, size=(k, 1))

    class LineWithSampler(LineDomain):
        def uniform_sampler(self):
            return Forward()

    assert isinstance(domain_uniform_sampler(LineDomain()), UniformSampler)
    own = domain_uniform_sampler(LineWithSampler())
    assert isinstance(own, Forward) and np.all(own.sample(None, 5, np.random.default_rng(0)) >= 0.5)


class SteppedLine(LineDomain):
    """The distance to the goal rounded up to whole units, so short steps make no progress."""

    def heuristic(self, instance, state: float) -> float:
        return float(np.ceil(super().heuristic(instance, state)))


def test_no_progress_successors_are_counted():
    result = _search(SteppedLine(), policy="bfs", budget=Budget(max_samples=300))
    nodes = result.nodes
    expected = sum(n.h == nodes[n.parent].h for n in nodes[1:])
    assert result.stats.no_progress == expected > 0
    assert result.stats.to_dict()["no_progress"] == expected


class _SleepingSampler:
    """The uniform sampler, sleeping before each call: wall-clock time passes, CPU time hardly."""

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        time.sleep(0.01)
        return UNIFORM.sample(context, k, rng)


@pytest.mark.parametrize("clock, stop", [("cpu", "max_expansions"), ("wall", "seconds")])
def test_the_seconds_budget_counts_the_clock_it_is_given(clock, stop):
    """20 expansions sleep 0.2 s: past a 0.05 s budget on the wall clock, far inside it on the
    searching thread's CPU clock; every search records both."""
    domain = LineDomain(min_step=0.95)  # hardly any step is feasible: no goal within 20 expansions
    budget = Budget(seconds=0.05, max_expansions=20, clock=clock)
    result = search(domain, domain.instance(0), _SleepingSampler(), np.random.default_rng(0), budget=budget)
    assert not result.success and result.stats.stop == stop
    assert result.stats.cpu_seconds < 0.05 <= result.stats.seconds


def test_a_budget_names_its_clock():
    with pytest.raises(ConfigError, match=r"^planner.budget.clock: must be one of \['cpu', 'wall'\] \(got 'gpu'\)"):
        Budget(seconds=1.0, clock="gpu")
