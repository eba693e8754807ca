"""sir scoring the whole action (``model.score_choice``, gandi.plan.views): on a domain whose
progress rests on the discrete choice it must beat sir on the continuous columns, and a ratio
that learned nothing must not."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers.lever_domain import LeverDomain, RelationalLeverDomain

from gandi.core.errors import ConfigError
from gandi.learn.options import ArchSettings, RatioSettings, SIRSettings
from gandi.learn.ratio.importance import fit_ratio
from gandi.learn.ratio.resampling import RatioScorer, scored_view, sir_sampler
from gandi.plan.data import ContextScaler, LabelledActions
from gandi.plan.experience import Episode, labelled_actions
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, search
from gandi.plan.views import ActionView

PLANNER = dict(k=3, policy="greedy", reconsider_penalty=1.0)


def _episodes(domain: LeverDomain, seeds: range) -> list[Episode]:
    uniform, episodes = domain_uniform_sampler(domain), []
    for seed in seeds:
        instance = domain.instance(seed)
        result = search(
            domain, instance, uniform, np.random.default_rng(seed), budget=Budget(max_samples=400), **PLANNER
        )
        if result.success:
            episodes.append(Episode.from_search(seed, domain.omega(instance), np.zeros(1), result))
    return episodes


def _scorer(data: LabelledActions, view: ActionView) -> RatioScorer:
    scaler = view.scaler
    contexts = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))

    def tensors(actions, ctx):
        return (
            torch.as_tensor(scaler.to_unit(actions), dtype=torch.float32),
            torch.as_tensor(contexts.apply(ctx), dtype=torch.float32),
        )

    spec = ArchSettings("dense", 4, (16,), (16,), (32, 32)).ratio(view.width, (2,))
    on, off = tensors(data.on_actions, data.on_contexts), tensors(data.off_actions, data.off_contexts)
    ratio, _ = fit_ratio(spec, on, off, RatioSettings(alpha=0.1, max_epochs=1500), seed=0)
    return RatioScorer(ratio, scaler, contexts)


def _solved(domain: LeverDomain, scorer: RatioScorer, view: ActionView) -> int:
    uniform = domain_uniform_sampler(domain)
    return sum(
        search(
            domain,
            domain.instance(s),
            sir_sampler(scorer, SIRSettings(), uniform, columns=view.at),
            np.random.default_rng(10_000 + s),
            budget=Budget(max_samples=18),
            **PLANNER,
        ).success
        for s in range(100, 160)
    )


@pytest.mark.parametrize("domain", [RelationalLeverDomain(), LeverDomain()], ids=["relational view", "one-hot"])
def test_scoring_the_choice_solves_more_where_progress_rests_on_it_and_a_flat_ratio_does_not(domain):
    """Four levers, one good per instance (shown in the context); uniform makes progress with
    probability 1/8. At 18 samples over 60 instances, sir scoring the lever must solve at least
    10 more than sir scoring the strength alone (measured: 32 and 25 against 8), and a ratio fit
    on shuffled on/off labels of the same whole-action rows no more than 6 more (7 and 6)."""
    episodes = _episodes(domain, range(30))
    whole, continuous = scored_view(domain, SIRSettings(score_choice=True)), scored_view(domain, SIRSettings())
    assert (whole.width, continuous.width) == ((2,) if isinstance(domain, RelationalLeverDomain) else (5,)) + (1,)
    data = {
        name: labelled_actions(episodes, view.rows) for name, view in (("whole", whole), ("continuous", continuous))
    }
    pooled = np.concatenate([data["whole"].on_actions, data["whole"].off_actions])
    contexts = np.concatenate([data["whole"].on_contexts, data["whole"].off_contexts])
    order = np.random.default_rng(0).permutation(len(pooled))  # on/off labels shuffled: nothing to learn
    n_on = data["whole"].n_on
    flat = LabelledActions(pooled[order[:n_on]], contexts[order[:n_on]], pooled[order[n_on:]], contexts[order[n_on:]])
    solved = {
        "continuous": _solved(domain, _scorer(data["continuous"], continuous), continuous),
        "whole": _solved(domain, _scorer(data["whole"], whole), whole),
        "flat": _solved(domain, _scorer(flat, whole), whole),
    }
    assert solved["whole"] >= solved["continuous"] + 10, solved
    assert solved["flat"] <= solved["continuous"] + 6, solved


def test_score_choice_on_a_domain_without_a_choice_is_refused_naming_the_key():
    from helpers.line_domain import LineDomain

    with pytest.raises(ConfigError, match="model.score_choice: line has no discrete choice"):
        scored_view(LineDomain(), SIRSettings(score_choice=True))
