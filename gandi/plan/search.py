"""The paper's Algorithm 1: heuristic search in continuous state-action spaces.

Pop the best node by the queue policy; if it is a goal, return; sample k actions at once from
the sampler; push the feasible successors; push the popped node back (reconsideration, which
makes the search probabilistically complete). The search ends as a failure when a budget runs
out: seconds (the searching thread's CPU time, or with ``clock="wall"`` the wall clock), sampled
actions, expansions or arm checks, whichever comes first; with a count budget and a seeded rng the
search is identical on every machine. Every search records both clocks.
"""

from __future__ import annotations

import dataclasses
import functools
import heapq
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

import numpy as np

from gandi.core.declare import (
    Added,
    Identity,
    above,
    at_least,
    check,
    choice_problem,
    declared,
    metadata,
    range_problem,
)
from gandi.core.errors import ConfigError
from gandi_tasks.base import PlanningDomain


class Sampler(Protocol):
    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        """k actions, shape (k, action_dim), for one context of shape context_shape."""


class BatchingSampler(Sampler, Protocol):
    """A sampler with ``lookahead`` > 0: when a node's actions run out it is handed the contexts
    of the next queued nodes too, and fills them all in one network call."""

    lookahead: int

    def needs_refill(self, context: np.ndarray, k: int) -> bool: ...

    def prefetch(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None: ...


@dataclass
class Node:
    id: int
    parent: int | None
    action: np.ndarray | None  # the action that led here from the parent
    context: np.ndarray | None  # the parent's context the action was sampled for
    state: Any
    depth: int
    g: float  # path cost (one per action)
    h: float
    expansions: int = 0  # times this node was expanded (reconsideration re-expands)


BUDGET_KEYS = ("seconds", "max_samples", "max_expansions", "max_checks")
CLOCKS = ("cpu", "wall")  # what Budget.seconds counts: the searching thread's CPU time, or the wall clock


@dataclass(frozen=True)
class Budget:
    """Any of the limits may be None; at least one must be set."""

    seconds: float | None = declared(None, range=above(0))
    max_samples: int | None = declared(None, range=above(0))
    max_expansions: int | None = declared(None, range=above(0))
    # the domain's arm checks (DomainBase.arm_checks), samplers' included
    max_checks: int | None = declared(None, added=Added(since="2026-12-17"), range=above(0))
    # runs before the key timed their searches on the wall clock; without a seconds budget the
    # clock changes no search, so the experience caches made before it keep their keys
    clock: str = declared(
        "cpu", added=Added("2026-12-24", "wall", frozenset({Identity.EXPERIENCE}), qualifies="seconds"), choices=CLOCKS
    )

    def __post_init__(self) -> None:
        if all(getattr(self, key) is None for key in BUDGET_KEYS):
            raise ConfigError(f"planner.budget: set at least one of {', '.join(BUDGET_KEYS)} (got all null)")
        check(self, "planner.budget")

    def elapsed(self) -> Callable[[], float]:
        """A clock that reads the seconds this budget counts since the call, for one search."""
        read = time.thread_time if self.clock == "cpu" else time.perf_counter
        start = read()
        return lambda: read() - start


@dataclass
class SearchStats:
    expansions: int = 0
    sampled_actions: int = 0
    no_progress: int = 0  # feasible successors whose heuristic equals their parent's
    infeasible: Counter = field(default_factory=Counter)  # reason -> count
    sampled_by_depth: Counter = field(default_factory=Counter)  # depth of the expanded node -> actions sampled
    feasible_by_depth: Counter = field(default_factory=Counter)  # depth of the expanded node -> feasible ones
    checks: int = 0  # the domain's arm checks during the search (DomainBase.arm_checks), samplers' included
    seconds: float = 0.0  # wall clock
    cpu_seconds: float = 0.0  # the searching thread's CPU time
    sampler_seconds: float = 0.0
    transition_seconds: float = 0.0
    prefiltered: int = 0  # candidates the domain's cheap checks refused and the prefilter redrew (not sampled actions)
    stop: str = ""  # "goal" | "empty_queue" | the budget key that ran out
    # on success, the smallest count budget under which this same search succeeds: one more than
    # what it had spent at the last budget test it passed (0: the root was a goal)
    needed: dict[str, int] = field(default_factory=dict)  # "samples" | "checks" | "expansions" -> budget

    def to_dict(self) -> dict[str, Any]:
        return {
            "expansions": self.expansions,
            "sampled_actions": self.sampled_actions,
            "checks": self.checks,
            "no_progress": self.no_progress,
            "infeasible": dict(self.infeasible),
            "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds,
            "sampler_seconds": self.sampler_seconds,
            "transition_seconds": self.transition_seconds,
            "prefiltered": self.prefiltered,
            "stop": self.stop,
            "needed": dict(self.needed),
        }


FEASIBLE = ""  # a draw's outcome when it was feasible; else the domain's reason for refusing it


@dataclass
class DrawLog:
    """Every action the search drew, by expansion: the tree keeps only the feasible ones."""

    nodes: list[int] = field(default_factory=list)  # the expanded node's id
    contexts: list[np.ndarray] = field(default_factory=list)  # the context its actions were drawn for
    actions: list[np.ndarray] = field(default_factory=list)  # (k, action_dim) each
    outcomes: list[list[str]] = field(default_factory=list)  # per action: FEASIBLE or the reason
    checks: list[int] = field(default_factory=list)  # the domain's arm checks of the expansion's k actions
    action_checks: list[list[int]] = field(default_factory=list)  # per action: its transition's own checks

    @property
    def n_draws(self) -> int:
        return sum(len(a) for a in self.actions)


@dataclass
class SearchResult:
    success: bool
    nodes: list[Node]  # the search tree; nodes[i].id == i, nodes[0] is the root
    goal: int | None
    stats: SearchStats
    draws: DrawLog | None = None  # every draw, when the search was asked to record them

    @property
    def path(self) -> list[int]:
        """Node ids from the root to the goal (empty on failure)."""
        if self.goal is None:
            return []
        ids: list[int] = []
        n: int | None = self.goal
        while n is not None:
            ids.append(n)
            n = self.nodes[n].parent
        return ids[::-1]

    @property
    def plan(self) -> list[np.ndarray]:
        return [cast(np.ndarray, self.nodes[i].action) for i in self.path[1:]]  # only the root has none


# Queue policies: the key ranks nodes (smallest pops first); ``order`` is the push counter.
# With reconsideration a popped node goes back into the queue, so each policy must still let
# its children come first:
# * dfs: deepest first, plus ``penalty`` per earlier expansion of the node (newest among equals).
#   A node that keeps failing sinks behind shallower ones, so the search backtracks. It is the
#   greedy policy with H = objects left, the paper's own "depth-first search ... is equivalent
#   to having a heuristic that estimates a cost-to-go by number of objects placed".
# * dfs_strict: deepest first, ignoring the penalty. The re-pushed node is again the deepest,
#   so the search never leaves it until it yields a child: a dead end is a certain failure and
#   a successful tree holds at most (k - 1) off-target actions per on-target one.
# * bfs: a FIFO queue over pushes, so a reconsidered node waits behind its new children (keying
#   on depth instead would re-expand the root for ever);
# * greedy on H (the paper's Algorithm 1) and A* on g + H, each plus ``penalty`` per earlier
#   expansion of the node. With continuous actions an A* root has the smallest g + H there is
#   and would be re-expanded for ever without it; penalty 0 gives the paper's pure greedy.
QUEUE_POLICIES: dict[str, Callable[[Node, int, float], tuple]] = {
    "greedy": lambda n, order, penalty: (n.h + penalty * n.expansions, -order),
    "astar": lambda n, order, penalty: (n.g + n.h + penalty * n.expansions, -order),
    "dfs": lambda n, order, penalty: (penalty * n.expansions - n.depth, -order),
    "dfs_strict": lambda n, order, penalty: (-n.depth, -order),
    "bfs": lambda n, order, penalty: (order,),
}


K_RANGE = at_least(1)


def sample_at(sampler: Sampler, context: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
    return sampler.sample(context, k, rng)


def prefiltered(
    actions: np.ndarray,
    draw: Callable[[int], np.ndarray],
    refused: Callable[[np.ndarray], np.ndarray],
    draws: int,
) -> tuple[np.ndarray, int]:
    """``actions`` with each one that ``refused`` marks drawn again (``draw(n)`` gives n more),
    until it passes or ``draws`` were drawn for it (the last is then kept, and the domain refuses
    it); and how many were drawn again."""
    actions = np.array(actions, dtype=float, copy=True)
    bad = np.asarray(refused(actions), dtype=bool)
    redrawn = 0
    for _ in range(draws - 1):
        slots = np.flatnonzero(bad)
        if not len(slots):
            break
        fresh = draw(len(slots))
        actions[slots] = fresh
        bad[slots] = refused(fresh)
        redrawn += len(slots)
    return actions, redrawn


POLICIES = tuple(sorted(QUEUE_POLICIES))


@dataclass(frozen=True)
class PlannerSettings:
    """Algorithm 1's settings as plain values (they travel to worker processes)."""

    policy: str = field(metadata=metadata(choices=POLICIES))
    k: int = field(metadata=metadata(range=K_RANGE))
    reconsider: bool
    reconsider_penalty: float = field(metadata=metadata(range=at_least(0)))
    budget: Budget
    # draws per returned action under which the domain's cheap refusals are redrawn (model.prefilter); None: none
    prefilter_draws: int | None = None

    def __post_init__(self) -> None:
        check(self, "planner")  # the policy's choices and k's range among the others

    @classmethod
    def from_config(cls, planner: Mapping[str, Any]) -> PlannerSettings:
        """From the ``planner`` config as a plain mapping."""
        b = planner["budget"]
        budget = Budget(**{key: b.get(key) for key in BUDGET_KEYS}, clock=b.get("clock", "cpu"))
        return cls(
            planner["policy"], planner["k"], bool(planner["reconsider"]), float(planner["reconsider_penalty"]), budget
        )

    def with_budget(self, budget: Budget) -> PlannerSettings:
        return dataclasses.replace(self, budget=budget)

    def with_prefilter(self, draws: int | None) -> PlannerSettings:
        return dataclasses.replace(self, prefilter_draws=draws)

    def plan(
        self,
        domain: PlanningDomain,
        instance: Any,
        sampler: Sampler,
        rng: np.random.Generator,
        record_draws: bool = False,
    ) -> SearchResult:
        return search(
            domain,
            instance,
            sampler,
            rng,
            k=self.k,
            policy=self.policy,
            budget=self.budget,
            reconsider=self.reconsider,
            reconsider_penalty=self.reconsider_penalty,
            record_draws=record_draws,
            prefilter_draws=self.prefilter_draws,
        )


def search(
    domain: PlanningDomain,
    instance: Any,
    sampler: Sampler,
    rng: np.random.Generator,
    *,
    k: int = 3,
    policy: str = "dfs",
    budget: Budget,
    reconsider: bool = True,
    reconsider_penalty: float = 0.0,
    start: Any | None = None,
    record_draws: bool = False,
    prefilter_draws: int | None = None,
) -> SearchResult:
    """Run Algorithm 1 on one instance; returns the tree, the goal node (if found) and stats.

    ``start`` replaces the instance's initial state as the root (solvability checks search from
    states inside a tree); depths then count from it. ``record_draws`` keeps every drawn action
    with its outcome (``SearchResult.draws``): what experience collection stores.
    ``prefilter_draws`` redraws the actions the domain's cheap checks refuse
    (``DomainBase.cheap_refusals``), up to that many draws per returned action (``prefiltered``).
    """
    # no PlannerSettings checked them
    problem = choice_problem("planner.policy", policy, POLICIES) or range_problem(
        "planner.k", k, K_RANGE, integer=True, nullable=False
    )
    if problem is not None:
        raise ConfigError(problem)
    key = QUEUE_POLICIES[policy]
    lookahead = int(getattr(sampler, "lookahead", 0))  # a batching sampler (BufferedSampler)
    batching = cast(BatchingSampler, sampler)  # used only when lookahead > 0
    stats = SearchStats()
    draws = DrawLog() if record_draws else None
    checks_before = domain.arm_checks()
    passed = {"samples": -1, "checks": -1, "expansions": -1}  # spent at the last budget test passed
    t0, cpu0 = time.perf_counter(), time.thread_time()
    elapsed = budget.elapsed()
    s0 = domain.initial_state(instance) if start is None else start
    nodes = [Node(0, None, None, None, s0, 0, 0.0, domain.heuristic(instance, s0))]
    queue: list[tuple[tuple, int]] = []
    pushes = 0

    def push(node: Node) -> None:
        nonlocal pushes
        heapq.heappush(queue, (key(node, pushes, reconsider_penalty), node.id))
        pushes += 1

    def finish(stop: str, goal: int | None) -> SearchResult:
        stats.stop, stats.seconds, stats.cpu_seconds = stop, time.perf_counter() - t0, time.thread_time() - cpu0
        if goal is not None:
            stats.needed = {unit: spent + 1 for unit, spent in passed.items()}
        return SearchResult(goal is not None, nodes, goal, stats, draws)

    push(nodes[0])
    while True:
        if not queue:
            return finish("empty_queue", None)
        node = nodes[heapq.heappop(queue)[1]]
        if domain.is_goal(instance, node.state):
            return finish("goal", node.id)
        if budget.seconds is not None and elapsed() >= budget.seconds:
            return finish("seconds", None)
        if budget.max_expansions is not None and stats.expansions >= budget.max_expansions:
            return finish("max_expansions", None)
        if budget.max_samples is not None and stats.sampled_actions >= budget.max_samples:
            return finish("max_samples", None)
        if budget.max_checks is not None and stats.checks >= budget.max_checks:
            return finish("max_checks", None)
        passed.update(samples=stats.sampled_actions, checks=stats.checks, expansions=stats.expansions)
        stats.expansions += 1
        node.expansions += 1
        context = domain.context(instance, node.state)
        t = time.perf_counter()
        if lookahead and batching.needs_refill(context, k):  # one call for the next nodes too
            upcoming = [nodes[i].state for _, i in heapq.nsmallest(lookahead, queue)]
            batching.prefetch([context, *(domain.context(instance, s) for s in upcoming)], k, rng)
        actions = sampler.sample(context, k, rng)
        if prefilter_draws is not None:
            actions, redrawn = prefiltered(
                actions,
                functools.partial(sample_at, sampler, context, rng),
                functools.partial(domain.cheap_refusals, instance, node.state),
                prefilter_draws,
            )
            stats.prefiltered += redrawn
        t_sampled = time.perf_counter()
        transitions = domain.step_many(instance, node.state, actions)
        stats.sampler_seconds += t_sampled - t
        stats.transition_seconds += time.perf_counter() - t_sampled
        checks = domain.arm_checks() - checks_before
        if draws is not None:
            draws.nodes.append(node.id)
            draws.contexts.append(context)
            draws.actions.append(np.asarray(actions))
            draws.checks.append(checks - stats.checks)
        stats.checks = checks
        stats.sampled_actions += len(actions)
        stats.sampled_by_depth[node.depth] += len(actions)
        outcomes = []
        for action, tr in zip(actions, transitions):
            if not tr.feasible:
                reason = tr.reason or "infeasible"
                stats.infeasible[reason] += 1
                outcomes.append(reason)
                continue
            outcomes.append(FEASIBLE)
            stats.feasible_by_depth[node.depth] += 1
            child = Node(
                len(nodes),
                node.id,
                np.asarray(action),
                context,
                tr.state,
                node.depth + 1,
                node.g + 1.0,
                domain.heuristic(instance, tr.state),
            )
            nodes.append(child)
            stats.no_progress += child.h == node.h
            push(child)
        if draws is not None:
            draws.outcomes.append(outcomes)
            draws.action_checks.append([tr.checks for tr in transitions])
        if reconsider:
            push(node)
