"""What the diagnostics count: where a search tree's samples went (``TreeAnatomy``), what each
sampler's draws are at the rollout states of each depth (``DepthCounts``), how a learned scorer
ranks uniform's draws there (``Ranking``), and success by budget."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from typing import Any, cast

import numpy as np

from gandi.core.stats import auc, wilson_interval
from gandi.plan.samplers import Sampler
from gandi.plan.search import SearchResult
from gandi.plan.solvability import SolvabilityOracle
from gandi_tasks.base import PlanningDomain


@dataclass
class DepthCounts:
    """One sampler's actions at the rollout states of one depth."""

    states: int = 0
    draws: int = 0
    feasible: int = 0
    no_progress: int = 0
    classified: int = 0
    dead_ends: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            **asdict(self),
            "feasible_fraction": _share(self.feasible, self.draws),
            "dead_end_fraction": _share(self.dead_ends, self.classified),
            "no_progress_fraction": _share(self.no_progress, self.feasible),
        }


Scores = Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]  # (context, actions) -> name -> score per action


@dataclass
class Ranking:
    """A learned scorer's scores (``Scores``: sir's w_hat, and with a feasibility model P_hat and
    their product) of uniform's draws at the rollout states, with what the draws turned out to
    be: feasible or not, and for the feasible ones judged, live or a dead end."""

    depths: list[int] = field(default_factory=list)
    scores: list[dict[str, np.ndarray]] = field(default_factory=list)
    feasible: list[np.ndarray] = field(default_factory=list)
    live: list[np.ndarray] = field(default_factory=list)  # 1 live, 0 dead end, nan not judged

    def add(self, depth: int, scores: dict[str, np.ndarray], feasible: list[bool], verdicts: list[bool]) -> None:
        flags = np.asarray(feasible, bool)
        live = np.full(len(flags), np.nan)
        live[np.flatnonzero(flags)[: len(verdicts)]] = verdicts
        self.depths.append(depth)
        self.scores.append(scores)
        self.feasible.append(flags)
        self.live.append(live)

    def to_dict(self) -> dict[str, Any]:
        """Per score, the AUC of ranking feasible draws above infeasible ones and live ones above
        dead ends (among the judged), pooled over the states and by depth."""
        if not self.scores:
            return {}
        depths = np.repeat(self.depths, [len(f) for f in self.feasible])
        feasible, live = np.concatenate(self.feasible), np.concatenate(self.live)
        judged = ~np.isnan(live)
        out: dict[str, Any] = {"draws": int(len(feasible)), "judged": int(judged.sum())}
        for name in self.scores[0]:
            score = np.concatenate([s[name] for s in self.scores])
            by_depth = [depths == d for d in range(int(depths.max()) + 1)]
            out[name] = {
                "feasible_auc": _rounded(auc(score, feasible)),
                "live_auc": _rounded(auc(score[judged], live[judged] == 1)),
                "feasible_auc_by_depth": [_rounded(auc(score[d], feasible[d])) for d in by_depth],
                "live_auc_by_depth": [_rounded(auc(score[d & judged], live[d & judged] == 1)) for d in by_depth],
            }
        return out


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 4)


@dataclass
class TreeAnatomy:
    """Where the sampled actions of failed searches went, and the data successful ones yield."""

    searches: int = 0
    successes: int = 0
    n_on: int = 0
    n_off: int = 0
    tree_nodes: int = 0
    failed_samples: int = 0
    at_dead_ends: int = 0
    infeasible_at_live: int = 0
    feasible_at_live: int = 0
    no_progress_at_live: int = 0

    def add_success(self, result: SearchResult) -> None:
        self.searches += 1
        self.successes += 1
        self.tree_nodes += len(result.nodes)
        self.n_on += len(result.path) - 1
        self.n_off += len(result.nodes) - len(result.path)

    def to_dict(self) -> dict[str, Any]:
        low, high = wilson_interval(self.successes, self.searches)
        return {
            "success_rate": _share(self.successes, self.searches),
            "ci95": [low, high],
            "instances": self.searches,
            "successes": self.successes,
            "off_on_ratio": _share(self.n_off, self.n_on),
            "n_on": self.n_on,
            "n_off": self.n_off,
            "mean_tree_size": self.tree_nodes / max(self.searches, 1),
            "failed_searches": self.searches - self.successes,
            "failed_samples": self.failed_samples,
            "failed_budget_below_dead_ends": _share(self.at_dead_ends, self.failed_samples),
            "failed_budget_infeasible_at_live": _share(self.infeasible_at_live, self.failed_samples),
            "failed_budget_feasible_at_live": _share(self.feasible_at_live, self.failed_samples),
            "failed_budget_no_progress_at_live": _share(self.no_progress_at_live, self.failed_samples),
        }


def _share(part: int, whole: int) -> float | None:
    return part / whole if whole else None


def add_failed_tree(anatomy: TreeAnatomy, result: SearchResult, k: int, live: Any) -> None:
    """Charge each expanded node's k samples per expansion to its state's kind.

    ``live(state)`` decides solvability; a node under a dead end is a dead end without asking.
    Node ids grow with creation, so parents are decided before their children.
    """
    anatomy.searches += 1
    anatomy.tree_nodes += len(result.nodes)
    children: dict[int, list[int]] = {}
    for n in result.nodes[1:]:
        children.setdefault(cast(int, n.parent), []).append(n.id)  # only the root has no parent
    dead: dict[int, bool] = {}
    for n in result.nodes:
        if n.expansions == 0:
            continue
        dead[n.id] = (n.parent is not None and dead.get(n.parent, False)) or not live(n.state)
        samples = n.expansions * k
        anatomy.failed_samples += samples
        if dead[n.id]:
            anatomy.at_dead_ends += samples
            continue
        kids = children.get(n.id, [])
        anatomy.feasible_at_live += len(kids)
        anatomy.infeasible_at_live += samples - len(kids)
        anatomy.no_progress_at_live += sum(result.nodes[c].h == n.h for c in kids)


def rollout_depths(
    domain: PlanningDomain,
    instance: Any,
    seed: int,
    samplers: dict[str, Sampler],
    oracle: SolvabilityOracle,
    max_depth: int,
    draws_per_state: int,
    classify_per_state: int,
    rngs: dict[str, np.random.Generator],
    counts: dict[str, list[DepthCounts]],
    rank: Scores | None = None,
    ranking: Ranking | None = None,
) -> None:
    """One uniform rollout through live states; at each, every sampler's draws are judged, and
    with ``rank`` uniform's draws are scored into ``ranking``.

    Each sampler draws from its own rng, and the rollout steps with uniform's, so the uniform
    numbers are the same whether or not a learned sampler is measured beside it."""
    state = domain.initial_state(instance)
    for depth in range(max_depth):
        if domain.is_goal(instance, state):
            return
        context = domain.context(instance, state)
        h = domain.heuristic(instance, state)
        next_states: list[Any] = []
        for name, sampler in samplers.items():
            c = _at_depth(counts[name], depth)
            c.states += 1
            actions = sampler.sample(context, draws_per_state, rngs[name])
            transitions = domain.step_many(instance, state, actions)
            feasible = [t.state for t in transitions if t.feasible]
            c.draws += len(actions)
            c.feasible += len(feasible)
            c.no_progress += sum(domain.heuristic(instance, s) == h for s in feasible)
            judged = feasible[:classify_per_state]
            verdicts = [oracle.solvable(instance, seed, s) for s in judged]
            c.classified += len(judged)
            c.dead_ends += sum(not v for v in verdicts)
            if name == "uniform":
                next_states = [s for s, v in zip(judged, verdicts) if v]
                if rank is not None and ranking is not None:
                    ranking.add(depth, rank(context, actions), [t.feasible for t in transitions], verdicts)
        if not next_states:
            return
        state = next_states[int(rngs["uniform"].integers(len(next_states)))]


def _at_depth(per_depth: list[DepthCounts], depth: int) -> DepthCounts:
    while len(per_depth) <= depth:
        per_depth.append(DepthCounts())
    return per_depth[depth]


def success_by_budget(samples_to_goal: list[int | None], budgets: Iterable[int], k: int) -> list[dict[str, Any]]:
    """Success at each count budget from searches at the largest: a budget b allows an
    expansion while fewer than b actions were sampled, so a search whose goal came after S
    samples succeeds under b iff S - k < b."""
    n = len(samples_to_goal)
    rows = []
    for b in budgets:
        solved = sum(s is not None and s - k < b for s in samples_to_goal)
        low, high = wilson_interval(solved, n)
        rows.append(
            {
                "max_samples": b,
                "successes": solved,
                "instances": n,
                "rate": solved / n,
                "ci95_low": low,
                "ci95_high": high,
            }
        )
    return rows
