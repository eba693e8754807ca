"""The interface a planning domain offers the planner and the learner.

The planner (``gandi.plan.search``) knows a domain only through these methods, and a sampler only
through ``sample(context, k, rng)``. Domains know nothing of learning.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Transition:
    """The result of applying an action: the next state, or why the action is infeasible."""

    state: Any | None
    reason: str | None = None  # e.g. "outside_bin", "overlap", "no_ik", "arm_collision", "approach_blocked"
    checks: int = 0  # the arm checks (DomainBase.arm_checks) that checking this action made

    @property
    def feasible(self) -> bool:
        return self.state is not None


# a staged sampler's learned base proposal (stow's): (obstacles (n, 2), placement (2,), uniform
# bases (m, 2)) -> the bases to try, in order
BaseOrder = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class PlanningDomain(Protocol):
    """A family of planning problems: instances from seeds, a transition, a goal, a heuristic,
    and the optional features ``DomainBase`` gives defaults for (a domain inherits it)."""

    name: str
    action_low: np.ndarray  # (action_dim,)
    action_high: np.ndarray

    @property
    def context_shape(self) -> tuple[int, ...]:
        """What the learned sampler conditions on."""

    @property
    def n_choices(self) -> int | None:
        """The size of a leading discrete choice in the action (``DomainBase.n_choices``)."""

    def instance(self, seed: int) -> Any:
        """Problem parameters omega for a seed (deterministic)."""

    def initial_state(self, instance: Any) -> Any:
        """s0 for the instance."""

    def is_goal(self, instance: Any, state: Any) -> bool: ...

    def step(self, instance: Any, state: Any, action: np.ndarray) -> Transition:
        """Apply one action; infeasible actions return a Transition with state None and a reason."""

    def step_many(self, instance: Any, state: Any, actions: np.ndarray) -> Sequence[Transition]:
        """Apply k actions from the same state (domains may batch cheap pre-checks)."""

    def heuristic(self, instance: Any, state: Any) -> float:
        """Estimated cost-to-go H(s)."""

    def context(self, instance: Any, state: Any) -> np.ndarray:
        """The vector or matrix the networks condition on, of shape context_shape."""

    def omega(self, instance: Any) -> np.ndarray:
        """The instance parameters as a plain vector, stored with each episode."""

    def arm_checks(self) -> int:
        """The costly feasibility checks made so far in this process (``DomainBase`` counts none)."""

    def cheap_refusals(self, instance: Any, state: Any, actions: np.ndarray) -> np.ndarray:
        """Which actions the checks before the arm check refuse (``DomainBase.cheap_refusals``)."""

    def uniform_sampler(self) -> Any | None:
        """The domain's own uninformed sampler, or None (``DomainBase.uniform_sampler``)."""

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> Any:
        """The instance of ``omega`` (``DomainBase.instance_from_omega``)."""

    def complete(self, instance: Any, state: Any) -> Any | None:
        """A fast completion to a goal state, or None (``DomainBase.complete``)."""

    def choice_view(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """A relational view of whole actions, the discrete choice included (``DomainBase.choice_view``)."""

    def choice_view_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box the rows of ``choice_view`` lie in (``DomainBase.choice_view``)."""


class DomainBase:
    """The optional features of a planning domain, with their defaults. Planning domains inherit
    it (beside ``PlanningDomain``'s required methods) and override what they offer; the planner,
    the learner and the report call these directly, and ``offers(domain, name)`` tells an
    override apart."""

    # The planner's action is [choice, *continuous] with the choice drawn uniformly by every
    # sampler (reconfiguration: which obstacle); action_low/high then bound the continuous part
    # only, which is what learned samplers model. None: actions are continuous.
    n_choices: int | None = None

    def uniform_sampler(self) -> Any | None:
        """A sampler (``sample(context, k, rng)``) that replaces uniform sampling over the action
        box as the uninformed baseline and the collector of experience (the paper's stow sampler
        draws base poses until one reaches); None keeps the box."""
        return None

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> Any:
        """The inverse of ``omega``, so costly instances can be cached on disk (gandi.plan.instances)."""
        raise NotImplementedError(f"{type(self).__name__} does not rebuild instances from omega")

    def complete(self, instance: Any, state: Any) -> Any | None:
        """A fast attempt to reach a goal from ``state``: a goal state, or None when it fails. A
        sufficient test of solvability, which gandi.diagnose tries before its backtracking
        search (bin packing: greedy packing in several orders); the default never completes."""
        return None

    def cheap_refusals(self, instance: Any, state: Any, actions: np.ndarray) -> np.ndarray:
        """Which of ``actions`` (n, d) at ``state`` the domain's cheap checks refuse, the ones
        that run before its arm check (outside the region, overlap, approach blocked), as (n,)
        booleans; the planner redraws these with ``model.prefilter``. The default refuses none."""
        return np.zeros(len(actions), dtype=bool)

    def arm_checks(self) -> int:
        """How many costly feasibility checks (an arm's IK and collision checks) this process has
        made so far, those inside the domain's samplers included; the planner charges a search
        what it grows by. The default domain has none to count."""
        return 0

    def choice_view(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """What a scorer of whole actions (sir with ``model.score_choice``) takes of ``actions``
        (n, d) at ``contexts`` (n, ...): rows (n, w) relating the discrete choice to the context
        (reconfiguration: the chosen obstacle and the placement in the target's frame), inside
        ``choice_view_box()``. The default declares none: the choice is then scored one-hot
        beside the continuous columns (``gandi.plan.views``)."""
        raise NotImplementedError(f"{type(self).__name__} declares no choice view")

    def choice_view_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of ``choice_view``'s rows."""
        raise NotImplementedError(f"{type(self).__name__} declares no choice view")


def offers(domain: object, feature: str) -> bool:
    """True when ``domain`` overrides DomainBase's default for ``feature``."""
    default = getattr(DomainBase, feature)
    return getattr(type(domain), feature, default) is not default
