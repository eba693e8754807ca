"""Action samplers: ``sample(context, k, rng)`` returns k actions for one context.

The planner (and the toy's evaluation) knows a sampler only through this call, plus, for a
sampler with ``lookahead`` > 0 (``gandi.learn.generators.generator.BufferedSampler``), ``needs_refill`` and
``prefetch``, through which it batches the network calls of the next queued nodes. Here: the
uninformed samplers and the wrappers that put a learned one into the planner's hands; no torch.
"""

from __future__ import annotations

from typing import Protocol, cast, runtime_checkable

import numpy as np

from gandi.plan.data import ActionScaler
from gandi.plan.search import BatchingSampler, Sampler  # the protocol lives with the planner that calls it
from gandi_tasks.base import PlanningDomain


@runtime_checkable
class TryRecorder(Protocol):
    """A sampler that can keep the inner tries its draws cost (stow's base search), for experience."""

    recording: bool

    def take_tries(self) -> np.ndarray:
        """The tries since the last call, one row each."""
        ...


def learns_base_proposal(domain: PlanningDomain) -> bool:
    """Whether the domain asks for a learned base proposal in sir's staged search (stow's
    ``domain.base_proposal=learned`` or ``learned_same_checks``)."""
    return getattr(domain, "base_proposal", "uniform") != "uniform"


def base_proposal_within_uniform_checks(domain: PlanningDomain) -> bool:
    """Whether the learned base proposal keeps to the uniform search's arm checks
    (``domain.base_proposal=learned_same_checks``)."""
    return getattr(domain, "base_proposal", "uniform") == "learned_same_checks"


class UniformSampler:
    """Uniform over the domain's action box."""

    def __init__(self, scaler: ActionScaler):
        self.scaler = scaler
        self._span = scaler.high - scaler.low

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        # numpy's uniform(low, high) is low + (high - low) * random(), draw for draw; with arrays
        # for low and high it is twice as slow as this
        return self.scaler.low + self._span * rng.random((k, self.scaler.dim))


def context_key(context: np.ndarray) -> bytes:
    """A node's context as the dict key a sampler keeps per-context draws under (its float32 bytes)."""
    return np.asarray(context, dtype=np.float32).tobytes()


def domain_uniform_sampler(domain: PlanningDomain) -> Sampler:
    """The domain's own uninformed sampler when it has one (stow: a uniform placement, then
    uniform base poses until one reaches it, as in the paper), else uniform over the action box."""
    own = domain.uniform_sampler()
    if own is not None:
        return own
    return UniformSampler(ActionScaler(np.asarray(domain.action_low), np.asarray(domain.action_high)))


class UniformChoice:
    """For domains whose action starts with a discrete choice (``domain.n_choices``, e.g. which
    object to move): the choice is drawn uniformly, as the paper does for every sampler, and the
    wrapped sampler supplies the continuous rest. Returns (k, 1 + continuous dims)."""

    def __init__(self, inner: Sampler, n_choices: int):
        self.inner, self.n_choices = inner, int(n_choices)
        self.lookahead = getattr(inner, "lookahead", 0)  # batching passes through (BufferedSampler)

    def needs_refill(self, context: np.ndarray, k: int) -> bool:
        return cast(BatchingSampler, self.inner).needs_refill(context, k)

    def prefetch(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None:
        cast(BatchingSampler, self.inner).prefetch(contexts, k, rng)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        choices = rng.integers(self.n_choices, size=k)
        return np.column_stack([choices.astype(float), self.inner.sample(context, k, rng)])


def planning_sampler(domain: PlanningDomain, learned: Sampler) -> Sampler:
    """A learned sampler of the continuous action as the planner calls it: with the domain's
    discrete choice drawn uniformly in front where the domain has one."""
    return learned if domain.n_choices is None else UniformChoice(learned, domain.n_choices)


class UniformMix:
    """Each of the k actions comes from ``uninformed`` with probability ``share``, else from
    ``learned``: a learned sampler that keeps the uninformed one's coverage, so the search
    stays probabilistically complete (Ichter, Harrison & Pavone, ICRA 2018). Batching passes
    through to the learned sampler."""

    def __init__(self, learned: Sampler, uninformed: Sampler, share: float):
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"eval.uniform_mix: must be in [0, 1] (got {share})")
        self.learned, self.uninformed, self.share = learned, uninformed, float(share)
        self.lookahead = getattr(learned, "lookahead", 0)

    def needs_refill(self, context: np.ndarray, k: int) -> bool:
        return cast(BatchingSampler, self.learned).needs_refill(context, k)

    def prefetch(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None:
        cast(BatchingSampler, self.learned).prefetch(contexts, k, rng)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        from_uniform = rng.random(k) < self.share
        n_uniform = int(from_uniform.sum())
        parts = {}
        if n_uniform < k:
            parts[False] = self.learned.sample(context, k - n_uniform, rng)
        if n_uniform:
            parts[True] = self.uninformed.sample(context, n_uniform, rng)
        out = np.empty((k, next(iter(parts.values())).shape[1]))
        for source, actions in parts.items():
            out[from_uniform == source] = actions
        return out


def learned_actions(domain: PlanningDomain, actions: np.ndarray) -> np.ndarray:
    """The columns of planner actions that learned samplers model (drops a leading discrete choice)."""
    return actions if domain.n_choices is None else actions[:, 1:]
