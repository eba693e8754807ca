"""``model=sir``: sampling-importance-resampling of an uninformed sampler by the ratio w_hat.

No generator is learned. At a node, the uninformed sampler (the domain's own, as the uniform
baseline uses) draws ``candidates`` (M) actions per requested one, w_hat(context, action) scores
all k * M in one network call, and k of them are returned: drawn without replacement with
probability proportional to max(w_hat, 0) ** (1 / temperature) (``select=sample``), or the k
highest (``select=top``, predicators' habit of taking the best of a base sampler's candidates
under a learned classifier). Every returned action is one the uninformed sampler could have
drawn, so the planner keeps its support, and with it probabilistic completeness.

The ratio is GANDI's net (``gandi.importance``), fit on the same data, bounded by RuLSIF's
alpha (0.1 by default here), and by default conditioned on the search state
(``model.domain_context=state``): p(s, a) / q(s, a) is p(a | s) / q(a | s) times a factor that
is constant at a node, which normalising over one node's candidates removes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import torch

from gandi.checkpoint import load_checkpoint
from gandi.data import ActionScaler, ContextScaler
from gandi.errors import CheckpointError, ConfigError
from gandi.importance import RatioModule
from gandi.nets import NetSpec
from gandi.samplers import UniformMix, domain_uniform_sampler, learned_actions
from gandi.search import Sampler
from tasks.base import DomainBase

SIR_FORMAT = "gandi.sir/1"  # the ratio net with the action box and context scaling it scores in
SIR_CHECKPOINT = "sir.pt"  # under the run's checkpoints/: the one checkpoint a sir run plans with
SELECT_MODES = ("sample", "top")
PROPOSALS = ("uniform",)
DOMAIN_CONTEXTS = ("state", "omega")


@dataclass(frozen=True)
class SIRSettings:
    """The planning-time keys of ``model=sir`` (the ratio's own are ``model.importance``)."""

    candidates: int = 8  # M: uninformed candidates per returned action
    temperature: float = 1.0  # tau: draw proportional to w_hat ** (1 / tau); lower is greedier
    select: str = "sample"  # sample: k drawn without replacement by weight; top: the k highest
    proposal: str = "uniform"  # where the candidates come from: the domain's uninformed sampler
    domain_context: str = "state"  # the domain.context this model asks for (bin packing, stow)

    def __post_init__(self) -> None:
        c = self.candidates
        if isinstance(c, bool) or not isinstance(c, int) or c < 1:
            raise ConfigError(f"model.candidates: must be an integer >= 1 (got {c!r})")
        t = self.temperature
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t) or t <= 0:
            raise ConfigError(f"model.temperature: must be a finite number > 0 (got {t!r})")
        for key, allowed in (("select", SELECT_MODES), ("proposal", PROPOSALS), ("domain_context", DOMAIN_CONTEXTS)):
            if getattr(self, key) not in allowed:
                raise ConfigError(f"model.{key}: must be one of {list(allowed)} (got {getattr(self, key)!r})")

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> "SIRSettings":
        """From the model group's values (``name`` and ``importance`` aside), refusing keys it does not have."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known - {"name", "importance"})
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: not a key of model=sir; its keys are {', '.join(sorted(known))}")
        return cls(**{k: v for k, v in options.items() if k in known})


class RatioScorer:
    """w_hat(context, action) in planner units: actions in the action box, raw contexts."""

    def __init__(self, ratio: RatioModule, scaler: ActionScaler, context_scaler: ContextScaler, device: str = "cpu"):
        self.ratio = ratio.to(device).eval()
        self.scaler, self.context_scaler, self.device = scaler, context_scaler, torch.device(device)
        self.context_shape = tuple(ratio.net.spec.context_shape)

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> "RatioScorer":
        """Rebuild from a run's ``checkpoints/sir.pt``."""
        ckpt = load_checkpoint(path, SIR_FORMAT, map_location=device)
        try:
            ratio = RatioModule(NetSpec.from_dict(ckpt["spec"]))
            ratio.load_state_dict(ckpt["module"])
            meta = ckpt["meta"]
            scaler = ActionScaler(np.asarray(meta["action_low"]), np.asarray(meta["action_high"]))
            context_scaler = ContextScaler.from_lists(meta["context_mean"], meta["context_std"])
        except (KeyError, RuntimeError, TypeError) as e:
            raise CheckpointError(f"{path}: ratio weights do not load: {e}") from e
        return cls(ratio, scaler, context_scaler, device)

    @torch.no_grad()
    def __call__(self, context: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """w_hat (clipped at 0) of each action row at one context, in one network call."""
        context = np.asarray(context, dtype=np.float32)
        if context.shape != self.context_shape:
            raise ValueError(f"context has shape {context.shape}, expected {self.context_shape} (domain.context_shape)")
        c = np.repeat(self.context_scaler.apply(context[None]), len(actions), axis=0)
        a = torch.as_tensor(self.scaler.to_unit(actions), dtype=torch.float32, device=self.device)
        return self.ratio.weights(a, torch.as_tensor(np.ascontiguousarray(c, dtype=np.float32),
                                                     device=self.device)).cpu().numpy().astype(np.float64)


Scorer = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (context, actions (n, d)) -> weights (n,)


def pick(weights: np.ndarray, k: int, select: str, temperature: float, rng: np.random.Generator) -> np.ndarray | None:
    """Indices of k of the candidates, or None when no weight is positive and finite (then the
    caller falls back to uninformed draws). ``sample`` draws without replacement proportional
    to weight ** (1 / temperature); when fewer than k weights count (positive, and not lost to
    underflow at a low temperature), those come first by weight and the rest are drawn
    uniformly from the zero-weight candidates. ``top`` takes the k highest (ties to the earlier
    candidate)."""
    w = np.where(np.isfinite(weights), np.clip(weights, 0.0, None), 0.0)
    positive = np.flatnonzero(w > 0)
    if len(positive) == 0:
        return None
    order = np.argsort(-w, kind="stable")
    if select == "top":
        return order[:k]
    log_w = np.log(w[positive])
    p = np.exp((log_w - log_w.max()) / temperature)  # the largest is 1: nothing overflows
    drawable = p > 0
    if drawable.sum() >= k:
        return rng.choice(positive[drawable], size=k, replace=False, p=p[drawable] / p[drawable].sum())
    ranked = order[:min(k, len(positive))]
    rest = np.setdiff1d(np.arange(len(w)), positive)
    return np.concatenate([ranked, rng.choice(rest, size=k - len(ranked), replace=False)])


class ResamplingSampler:
    """k of ``candidates`` x k draws of ``proposal``, chosen by ``scorer`` (see the module docstring).

    ``columns`` maps the proposal's actions to what the scorer takes (a domain's leading
    discrete choice dropped). ``fallbacks`` counts the nodes whose weights were all zero or not
    finite, which got the proposal's first k candidates (uninformed draws)."""

    def __init__(self, proposal: Sampler, scorer: Scorer, settings: SIRSettings = SIRSettings(),
                 columns: Callable[[np.ndarray], np.ndarray] = lambda a: a):
        self.proposal, self.scorer, self.settings, self.columns = proposal, scorer, settings, columns
        self.fallbacks = 0
        self.calls = 0

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        self.calls += 1
        candidates = self.proposal.sample(context, k * self.settings.candidates, rng)
        chosen = pick(self.scorer(context, self.columns(candidates)), k, self.settings.select,
                      self.settings.temperature, rng)
        if chosen is None:
            self.fallbacks += 1
            return candidates[:k]
        return candidates[chosen]


def resampling_planning_sampler(domain: DomainBase, scorer: Scorer, options: Mapping[str, Any],
                                uniform_mix: float = 0.0) -> Sampler:
    """``model=sir`` as evaluation plans with it: the domain's uninformed sampler (its discrete
    choice included) resampled by ``scorer`` on the continuous columns, and with
    ``uniform_mix`` > 0 each action drawn from the uninformed sampler alone with that probability."""
    uninformed = domain_uniform_sampler(domain)
    sampler: Sampler = ResamplingSampler(uninformed, scorer, SIRSettings.from_options(options),
                                         columns=lambda actions: learned_actions(domain, actions))
    return sampler if uniform_mix == 0.0 else UniformMix(sampler, uninformed, uniform_mix)
