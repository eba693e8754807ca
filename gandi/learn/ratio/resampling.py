"""``model=sir``: sampling-importance-resampling of an uninformed sampler by the ratio w_hat.

No generator is learned. At a node, the uninformed sampler (the domain's own, as the uniform
baseline uses) draws ``candidates`` (M) actions per requested one, w_hat(context, action) scores
all k * M in one network call, and k of them are returned: drawn without replacement with
probability proportional to max(w_hat, 0) ** (1 / temperature) (``select=sample``), or the k
highest (``select=top``, predicators' habit of taking the best of a base sampler's candidates
under a learned classifier). Every returned action is one the uninformed sampler could have
drawn, so the planner keeps its support, and with it probabilistic completeness.

A staged uninformed sampler (``StagedSampler``: stow's draws a placement, then searches for a
base that reaches it) is resampled at its first stage with ``staged`` (the default): the ratio
is fit on the first-stage columns, the M x k candidates are placements, and only the k chosen
ones pay the costly second stage, so a node costs the arm checks of a uniform node.

The ratio is GANDI's net (``gandi.learn.ratio.importance``), fit on the same data, bounded by RuLSIF's
alpha (0.1 by default here), and by default conditioned on the search state
(``model.domain_context=state``): p(s, a) / q(s, a) is p(a | s) / q(a | s) times a factor that
is constant at a node, which normalising over one node's candidates removes.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, cast, runtime_checkable

import numpy as np
import torch

from gandi.core.errors import CheckpointError, ConfigError
from gandi.learn.classifiers.base_reach import base_ranking
from gandi.learn.classifiers.feasibility import FeasibilityScorer, classifier_from_entry
from gandi.learn.generators.generator import BufferedSampler, GeneratorSampler
from gandi.learn.numpy_head import ScaledNet
from gandi.learn.options import NetSpec, SIRSettings
from gandi.learn.ratio.importance import RatioModule
from gandi.learn.training.checkpoint import load_checkpoint
from gandi.plan.data import ActionScaler, ContextScaler, scalers_from_meta
from gandi.plan.samplers import (
    UniformMix,
    base_proposal_within_uniform_checks,
    context_key,
    domain_uniform_sampler,
    learns_base_proposal,
    planning_sampler,
)
from gandi.plan.search import Sampler
from gandi.plan.views import ActionView, learned_view, whole_action_view
from gandi_tasks.base import PlanningDomain

SIR_FORMAT = "gandi.sir/1"  # the ratio net with the action box and context scaling it scores in
SIR_CHECKPOINT = "sir.pt"  # under the run's checkpoints/: the one checkpoint a sir run plans with
AUTO_EXPANSIONS_CAP = 8  # model.expansions_per_call=null scores at most this many expansions of a node at once


@runtime_checkable
class StagedSampler(Protocol):
    """An uninformed sampler that draws an action in two stages: a cheap first part
    (``first_stage_dim`` leading columns, no arm check), then the costly rest given it."""

    first_stage_dim: int

    def first_stage(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray: ...

    def complete(self, context: np.ndarray, first: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


def staged_proposal(uninformed: Sampler, domain: PlanningDomain, settings: SIRSettings) -> StagedSampler | None:
    """``uninformed`` (the domain's) when ``model=sir`` resamples it at its first stage, else None."""
    if not settings.staged or settings.generator is not None or domain.n_choices is not None:
        return None
    return uninformed if isinstance(uninformed, StagedSampler) else None


def scored_view(domain: PlanningDomain, settings: SIRSettings | None) -> ActionView:
    """What sir's ratio is fit on and scores: with ``model.score_choice`` the whole action
    (``whole_action_view``); else the continuous columns, only the first stage's when staged."""
    settings = settings or SIRSettings()
    if settings.score_choice:
        return whole_action_view(domain)
    staged = staged_proposal(domain_uniform_sampler(domain), domain, settings)
    return learned_view(domain, None if staged is None else int(staged.first_stage_dim))


class RatioScorer:
    """w_hat(context, action) in planner units: actions in the action box, raw contexts. A
    dense ratio net runs in numpy (``DenseHead``), a conv one in torch."""

    def __init__(
        self,
        ratio: RatioModule,
        scaler: ActionScaler,
        context_scaler: ContextScaler,
        device: str = "cpu",
        temperature: float | None = None,
        feasibility: FeasibilityScorer | None = None,
        base_reach: FeasibilityScorer | None = None,
    ):
        """``temperature``: the one fitted for ``model.target_ess`` (``gandi.learn.ratio.sharpness``), if
        any; ``feasibility``: P_hat ** power, by which every weight is multiplied (``model.feasibility``);
        ``base_reach``: the model that orders a staged sampler's base search (``domain.base_proposal``)."""
        self.ratio = ratio.to(device).eval()
        self.scaler, self.context_scaler = scaler, context_scaler
        self.context_shape = tuple(ratio.net.spec.context_shape)
        self.head = ScaledNet(self.ratio.net, scaler, context_scaler, device)
        self.temperature = temperature
        self.feasibility = feasibility
        self.base_reach = base_reach

    def settings_for(self, settings: SIRSettings) -> SIRSettings:
        """``settings`` with the fitted temperature in place of ``model.temperature`` when
        ``model.target_ess`` asked for one."""
        if settings.target_ess is None:
            return settings
        if self.temperature is None:
            raise CheckpointError(
                "model.target_ess: this sir checkpoint was fit without it, so it has no fitted temperature; "
                "retrain with model.target_ess set, or evaluate it with model.target_ess=null"
            )
        return dataclasses.replace(settings, temperature=self.temperature)

    def scoring(self, settings: SIRSettings) -> RatioScorer:
        """This scorer as ``settings`` ask: with P_hat ** ``model.feasibility_power`` where
        ``model.feasibility``, the ratio alone where not (a checkpoint with a feasibility model
        can be evaluated either way)."""
        if settings.feasibility and self.feasibility is None:
            raise CheckpointError(
                "model.feasibility: this sir checkpoint was fit without a feasibility model; retrain with "
                "model.feasibility=true, or evaluate it with model.feasibility=false"
            )
        scorer = copy.copy(self)
        scorer.feasibility = (
            dataclasses.replace(self.feasibility, power=settings.feasibility_power)
            if settings.feasibility and self.feasibility is not None
            else None
        )
        return scorer

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> RatioScorer:
        """Rebuild from a run's ``checkpoints/sir.pt``."""
        ckpt = load_checkpoint(path, SIR_FORMAT, map_location=device)
        try:
            ratio = RatioModule(NetSpec.from_dict(ckpt["spec"]))
            ratio.load_state_dict(ckpt["module"])
            scaler, context_scaler = scalers_from_meta(ckpt["meta"])
            feasibility = ckpt.get("feasibility")
            if feasibility is not None:  # in the ratio's units
                feasibility = classifier_from_entry(feasibility, device, (scaler, context_scaler))
            reach = ckpt.get("base_reach")
            if reach is not None:
                reach = classifier_from_entry(reach, device)
        except (KeyError, RuntimeError, TypeError) as e:
            raise CheckpointError(f"{path}: ratio weights do not load: {e}") from e
        return cls(ratio, scaler, context_scaler, device, ckpt.get("temperature"), feasibility, reach)

    def __call__(self, context: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """w_hat (clipped at 0) of each action row at one context, in one network call."""
        return self.many(np.asarray(context)[None], np.asarray(actions)[None])[0]

    @torch.no_grad()
    def many(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """w_hat (clipped at 0), times P_hat ** power with a feasibility model, shape (m, n), of
        ``actions`` (m, n, d) at ``contexts`` (m, ...), in one call."""
        contexts = np.asarray(contexts, dtype=np.float32)
        if contexts.shape[1:] != self.context_shape:
            raise ValueError(
                f"contexts have shape {contexts.shape[1:]}, expected {self.context_shape} (domain.context_shape)"
            )
        unit, scaled = self.head.inputs(contexts, actions)
        w = np.maximum(self.head.outputs(unit, scaled), 0.0)
        if self.feasibility is None:
            return w
        if self.feasibility.head.shares_scalers(self.head):  # scaled once for both nets
            return w * self.feasibility.at_inputs(unit, scaled)
        return w * self.feasibility.many(contexts, actions)

    def ratio_many(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """w_hat alone (clipped at 0), shape (m, n), without the feasibility model."""
        return np.maximum(self.head.outputs(*self.head.inputs(contexts, actions)), 0.0)


Scorer = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (context, actions (n, d)) -> weights (n,)


def pick(weights: np.ndarray, k: int, select: str, temperature: float, rng: np.random.Generator) -> np.ndarray | None:
    """Indices of k of the candidates, or None when no weight is positive and finite (then the
    caller falls back to uninformed draws). ``sample`` draws without replacement proportional
    to weight ** (1 / temperature), in the order of successive draws; when fewer than k weights
    count (positive, and not lost to underflow at a low temperature), those come first by
    weight and the rest are drawn uniformly from the others. ``top`` takes the k highest (ties
    to the earlier candidate)."""
    w = np.where(np.isfinite(weights) & (weights > 0), weights, 0.0)
    if not w.any():
        return None
    if select == "top":
        return np.argsort(-w, kind="stable")[:k]
    p = w if temperature == 1.0 else (w / w.max()) ** (1.0 / temperature)  # the largest is 1: no overflow
    if np.count_nonzero(p) >= k:
        # successive draws without replacement: the k smallest of Exp(1) / p (Efraimidis and
        # Spirakis), ten times cheaper than rng.choice(replace=False, p=...)
        with np.errstate(divide="ignore"):
            keys = rng.exponential(size=len(p)) / p
        first = np.argpartition(keys, k - 1)[:k]
        return first[np.argsort(keys[first])]
    ranked = np.argsort(-w, kind="stable")[: min(k, np.count_nonzero(w))]
    rest = np.flatnonzero(w == 0)
    return np.concatenate([ranked, rng.choice(rest, size=k - len(ranked), replace=False)])


def stacked(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.stack(arrays)``, without its cost for the usual single array."""
    return np.asarray(arrays[0])[None] if len(arrays) == 1 else np.stack(arrays)


def pick_rows(
    weights: np.ndarray, k: int, select: str, temperature: float, rng: np.random.Generator
) -> list[np.ndarray | None]:
    """``pick`` for each row of ``weights`` (r, n): the same distribution per row, the keys of
    every regular row (at least k weights that count) drawn in one call."""
    w = np.where(np.isfinite(weights) & (weights > 0), weights, 0.0)
    if select == "top":
        order = np.argsort(-w, axis=1, kind="stable")[:, :k]
        return [order[i] if w[i].any() else None for i in range(len(w))]
    if temperature == 1.0:
        p = w
    else:
        peak = w.max(axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.where(peak > 0, w / np.where(peak > 0, peak, 1.0), 0.0) ** (1.0 / temperature)
    regular = ((p > 0).sum(axis=1) >= k).tolist()
    with np.errstate(divide="ignore", invalid="ignore"):
        keys = rng.exponential(size=w.shape) / p
    first = np.argsort(keys, axis=1)[:, :k]  # for a few dozen columns cheaper than argpartition, then argsort
    return [first[i] if regular[i] else pick(weights[i], k, select, temperature, rng) for i in range(len(w))]


class ResamplingSampler:
    """k of ``candidates`` x k draws of ``proposal``, chosen by ``scorer`` (see the module docstring).

    ``columns`` maps the proposal's actions at a context to what the scorer takes
    (``gandi.plan.views.ActionView.at``: by default a domain's leading discrete choice dropped).
    ``fallbacks`` counts the expansions whose candidates' weights were all zero or not finite
    (when they were scored), which get their first k candidates (uninformed draws)."""

    def __init__(
        self,
        proposal: Sampler,
        scorer: Scorer,
        settings: SIRSettings = SIRSettings(),
        columns: Callable[[np.ndarray, np.ndarray], np.ndarray] = lambda c, a: a,
        staged: StagedSampler | None = None,
        lookahead: int = 0,
    ):
        """With ``staged``, candidates are its first stages and only the chosen are completed
        (``proposal`` and ``columns`` are then not used). The candidates of a context's next
        expansions (``expansions_per_fill``), and with ``lookahead`` > 0 of the next queued
        nodes', are drawn, scored and chosen in one call and kept per context (``_fill``): the
        same distribution for each expansion, in fewer calls."""
        self.proposal, self.scorer, self.settings, self.columns = proposal, scorer, settings, columns
        self.staged, self.lookahead = staged, lookahead
        self.fallbacks = 0
        self.calls = 0
        self._chosen: dict[bytes, tuple[int, list[np.ndarray]]] = {}  # context -> (k, chosen per expansion)
        self._expanded: set[bytes] = set()  # the contexts sample() was called at

    def expansions_per_fill(self) -> int:
        """How many expansions of a context ``_fill`` scores: the setting, or with None the mean
        expansions per context so far (a backtracking DFS re-expands a node several times, a
        BFS about once), rounded and capped, so that few scored candidates go unused."""
        fixed = self.settings.expansions_per_call
        if fixed is not None:
            return fixed
        return int(min(AUTO_EXPANSIONS_CAP, max(1, round(self.calls / max(len(self._expanded), 1)))))

    def _draw(self, context: np.ndarray, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """n candidates at ``context`` and the columns the scorer takes of them."""
        if self.staged is not None:
            first = self.staged.first_stage(context, n, rng)
            return first, first
        candidates = self.proposal.sample(context, n, rng)
        return candidates, self.columns(context, candidates)

    def _fill(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None:
        """For each context, the chosen candidates of its next expansions (``expansions_per_fill``):
        each expansion's k * M candidates are its own, scored in one call for all."""
        r, n = self.expansions_per_fill(), k * self.settings.candidates
        drawn = [self._draw(c, r * n, rng) for c in contexts]
        scored = stacked([d[1] for d in drawn])
        many = getattr(self.scorer, "many", None)
        weights = (
            many(stacked(contexts), scored)
            if many is not None
            else np.stack([self.scorer(c, a) for c, a in zip(contexts, scored)])
        )
        picks = pick_rows(
            weights.reshape(len(contexts) * r, n), k, self.settings.select, self.settings.temperature, rng
        )
        for i, c in enumerate(contexts):
            chosen = []
            for j in range(r):
                candidates = drawn[i][0][j * n : (j + 1) * n]
                idx = picks[i * r + j]
                if idx is None:
                    self.fallbacks += 1
                chosen.append(candidates[:k] if idx is None else candidates[idx])
            self._chosen[context_key(c)] = (k, chosen)

    def _dry(self, key: bytes, k: int) -> bool:
        """Whether the context of ``key`` has no chosen candidates left for k actions."""
        held = self._chosen.get(key)
        return held is None or held[0] != k or not held[1]

    def needs_refill(self, context: np.ndarray, k: int) -> bool:
        return self._dry(context_key(context), k)

    def prefetch(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None:
        """Fill, in one call, every distinct context of ``contexts`` whose chosen candidates ran out."""
        dry: dict[bytes, np.ndarray] = {}
        for c in contexts:
            key = context_key(c)
            if key not in dry and self._dry(key, k):
                dry[key] = c
        if dry:
            self._fill(list(dry.values()), k, rng)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        self.calls += 1
        key = context_key(context)
        self._expanded.add(key)
        if self._dry(key, k):
            self._fill([context], k, rng)
        chosen = self._chosen[key][1].pop(0)
        return chosen if self.staged is None else self.staged.complete(context, chosen, rng)


@functools.lru_cache(maxsize=4)
def trained_generator(path: str) -> GeneratorSampler:
    """The generator of ``path``, loaded once per process (evaluation builds a sampler per trial)."""
    return GeneratorSampler.from_checkpoint(path)


def sir_sampler(
    scorer: Scorer,
    options: SIRSettings | None,
    uninformed: Sampler,
    *,
    proposal: Sampler | None = None,
    columns: Callable[[np.ndarray, np.ndarray], np.ndarray] = lambda c, a: a,
    staged: StagedSampler | None = None,
    lookahead: int = 0,
    uniform_mix: float = 0.0,
) -> Sampler:
    """``model=sir``'s sampler, the one wiring of it: ``proposal``'s candidates (by default the
    ``uninformed`` sampler's) resampled by ``scorer`` (at the temperature its checkpoint holds,
    where it has one), and with ``uniform_mix`` > 0 each action drawn from ``uninformed`` alone
    with that probability."""
    settings = options or SIRSettings()
    if isinstance(scorer, RatioScorer):
        settings = scorer.settings_for(settings)
        scorer = scorer.scoring(settings)
    sampler: Sampler = ResamplingSampler(
        uninformed if proposal is None else proposal,
        scorer,
        settings,
        columns=columns,
        staged=staged,
        lookahead=lookahead,
    )
    return sampler if uniform_mix == 0.0 else UniformMix(sampler, uninformed, uniform_mix)


def with_base_proposal(staged: StagedSampler | None, domain: PlanningDomain, scorer: Scorer) -> StagedSampler | None:
    """``staged`` with its base search ordered by the checkpoint's base reach where the domain
    asks for a learned base proposal (``domain.base_proposal=learned``)."""
    if not learns_base_proposal(domain):
        return staged
    reach = getattr(scorer, "base_reach", None)
    if staged is None or not hasattr(staged, "base_order"):
        raise ConfigError(
            "domain.base_proposal: learned orders sir's staged base search (model.staged=true on stow), "
            "which this sampler does not run"
        )
    if reach is None:
        raise CheckpointError(
            "domain.base_proposal: this sir checkpoint holds no base reach model; retrain it with "
            "domain.base_proposal=learned, or evaluate it with domain.base_proposal=uniform"
        )
    same_checks = base_proposal_within_uniform_checks(domain)
    return cast(
        StagedSampler,
        dataclasses.replace(cast(Any, staged), base_order=base_ranking(reach), same_checks=same_checks),
    )


def resampling_planning_sampler(
    domain: PlanningDomain,
    scorer: Scorer,
    options: SIRSettings | None,
    uniform_mix: float = 0.0,
    lookahead: int = 0,
    buffer_size: int = 256,
) -> Sampler:
    """``model=sir`` as a planning domain plans with it: the domain's uninformed sampler (its
    discrete choice included) resampled by the scorer of its ``scored_view`` (``sir_sampler``).
    ``lookahead`` (``eval.sampler_lookahead``) queued nodes are scored in the same call. With
    ``model.generator`` the candidates are that trained generator's, buffered per context
    (``buffer_size``, ``eval.sampler_buffer``), which corrects the GAN by the ratio."""
    uninformed = domain_uniform_sampler(domain)
    settings = options or SIRSettings()
    staged = with_base_proposal(staged_proposal(uninformed, domain, settings), domain, scorer)
    proposal = None
    if settings.generator is not None:  # a GAN's draws, its discrete choice (if any) uniform in front
        proposal = planning_sampler(domain, BufferedSampler(trained_generator(settings.generator), buffer_size))
    view = scored_view(domain, settings)
    width = getattr(getattr(scorer, "scaler", None), "dim", None)
    if width is not None and width != view.width:
        raise CheckpointError(
            f"the sir checkpoint scores {width} action columns, but model=sir with model.staged="
            f"{str(settings.staged).lower()} and model.score_choice={str(settings.score_choice).lower()} on "
            f"{domain.name} scores {view.width}: evaluate it with the settings it was trained with"
        )
    return sir_sampler(
        scorer,
        settings,
        uninformed,
        proposal=proposal,
        columns=view.at,
        staged=staged,
        lookahead=lookahead,
        uniform_mix=uniform_mix,
    )
