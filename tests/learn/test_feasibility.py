"""The feasibility model (gandi.learn.classifiers.feasibility): its held-out measures on known answers, its
fit on draws that carry a signal and on draws that carry none, its planning-time scorer, and sir
weighing candidates by it on a domain where most uniform draws are refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers.line_domain import LineDomain, line_experience
from helpers.searches import solved as solved_searches

from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.stats import auc
from gandi.learn.classifiers.feasibility import FeasibilityScorer, calibration, fit_feasibility, split_episodes
from gandi.learn.options import ArchSettings, FeasibilitySettings, RatioSettings, SIRSettings
from gandi.learn.ratio.importance import fit_ratio
from gandi.learn.ratio.resampling import RatioScorer, sir_sampler
from gandi.plan.data import ActionScaler, ContextScaler, LabelledDraws
from gandi.plan.experience import labelled_actions, labelled_draws
from gandi.plan.samplers import UniformSampler

BOX = ActionScaler(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
FAST = FeasibilitySettings(max_epochs=80, patience=10)


def test_auc_and_calibration_on_known_answers():
    y = np.array([0, 0, 1, 1], bool)
    assert auc(np.array([0.1, 0.2, 0.3, 0.4]), y) == 1.0
    assert auc(np.array([0.4, 0.3, 0.2, 0.1]), y) == 0.0
    assert auc(np.full(4, 0.5), y) == 0.5  # ties count one half
    assert auc(np.array([0.1, 0.2]), np.array([1, 1], bool)) is None
    ece, bins = calibration(np.array([0.05, 0.05, 0.95, 0.95]), np.array([0, 0, 1, 1]))
    assert ece == pytest.approx(0.05) and [b[2] for b in bins] == [2, 2]


def test_episodes_are_held_out_whole():
    episode = np.repeat(np.arange(10), 5)
    train, held = split_episodes(episode, 0.2, np.random.default_rng(0))
    assert len(set(episode[held])) == 2 and not set(episode[held]) & set(episode[train])
    with pytest.raises(ConfigError, match="train.episodes: the feasibility model holds out whole episodes"):
        split_episodes(np.zeros(5, int), 0.2, np.random.default_rng(0))


def _draws(seed: int, flat: bool) -> LabelledDraws:
    """2-d actions at 1-d contexts over 10 episodes; feasible iff a0 > c / 2, or with ``flat``
    at random with the same share."""
    rng = np.random.default_rng(seed)
    n = 4000
    actions, contexts = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 1))
    feasible = actions[:, 0] > contexts[:, 0] / 2
    if flat:
        feasible = rng.random(n) < feasible.mean()
    return LabelledDraws(actions, contexts, feasible, np.repeat(np.arange(10), n // 10))


def _fit(draws: LabelledDraws):
    spec = ArchSettings("dense", 4, (16,), (16,), (32, 32)).ratio(2, (1,))
    return fit_feasibility(spec, draws, BOX, ContextScaler.fit(draws.contexts), FAST, seed=0)


def test_the_fit_ranks_held_out_draws_where_feasibility_depends_on_the_action_and_not_where_it_does_not():
    _, summary = _fit(_draws(0, flat=False))
    assert summary["auc"] > 0.95 and summary["log_loss"] < 0.5 * summary["log_loss_constant"], summary
    _, flat = _fit(_draws(0, flat=True))
    assert abs(flat["auc"] - 0.5) < 0.1 and flat["log_loss"] > 0.95 * flat["log_loss_constant"], flat


def test_the_numpy_scorer_is_the_nets_probability_to_the_power():
    draws = _draws(1, flat=False)
    module, _ = _fit(draws)
    context_scaler = ContextScaler.fit(draws.contexts)
    contexts, actions = draws.contexts[:3], draws.actions[:15].reshape(3, 5, 2)
    scorer = FeasibilityScorer(module, BOX, context_scaler, power=2.0)
    assert scorer.dense is not None
    with torch.no_grad():
        p = module.probabilities(
            torch.as_tensor(BOX.to_unit(actions.reshape(15, 2)), dtype=torch.float32),
            torch.as_tensor(context_scaler.apply(np.repeat(contexts, 5, axis=0)), dtype=torch.float32),
        )
    np.testing.assert_allclose(scorer.many(contexts, actions), p.numpy().reshape(3, 5) ** 2, rtol=1e-4, atol=1e-6)


def test_on_a_domain_that_refuses_most_draws_sir_with_feasibility_solves_more_and_a_flat_model_does_not():
    """The line refuses every step below 0.6 (80% of uniform draws); the ratio sees only the
    feasible tree edges. Weighing candidates by P_hat must solve at least 15 more of 60 searches
    at 18 samples than sir alone (measured: 60 against 17); a feasibility model fit on shuffled
    labels must not help (18)."""
    domain = LineDomain(min_step=0.6)
    episodes = line_experience(domain, range(20))
    data, draws = labelled_actions(episodes), labelled_draws(episodes)
    assert draws is not None and len(draws) > data.n_on + data.n_off and draws.feasible.mean() < 0.35
    scaler = ActionScaler(domain.action_low, domain.action_high)
    contexts = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))

    def tensors(a, c):
        return torch.as_tensor(scaler.to_unit(a), dtype=torch.float32), torch.as_tensor(
            contexts.apply(c), dtype=torch.float32
        )

    spec = ArchSettings("dense", 4, (16,), (16,), (32, 32)).ratio(1, (1,))
    ratio, _ = fit_ratio(
        spec,
        tensors(data.on_actions, data.on_contexts),
        tensors(data.off_actions, data.off_contexts),
        RatioSettings(alpha=0.1, max_epochs=1000),
        seed=0,
    )
    shuffled = LabelledDraws(
        draws.actions, draws.contexts, np.random.default_rng(0).permutation(draws.feasible), draws.episode
    )
    feasibility = {
        name: FeasibilityScorer(fit_feasibility(spec, d, scaler, contexts, FAST, seed=0)[0], scaler, contexts)
        for name, d in (("learned", draws), ("flat", shuffled))
    }
    uniform = UniformSampler(scaler)
    solved = {}
    for name, model in (("sir", None), ("learned", feasibility["learned"]), ("flat", feasibility["flat"])):
        scorer = RatioScorer(ratio, scaler, contexts, feasibility=model)
        solved[name] = solved_searches(
            domain, sir_sampler(scorer, SIRSettings(feasibility=model is not None), uniform), samples=18
        )
    assert solved["learned"] >= solved["sir"] + 15, solved
    assert solved["flat"] <= solved["sir"] + 8, solved


def test_a_checkpoint_without_a_feasibility_model_is_refused_by_model_feasibility():
    draws = _draws(2, flat=False)
    spec = ArchSettings("dense", 4, (16,), (16,), (8,)).ratio(2, (1,))
    ratio, _ = fit_ratio(
        spec,
        (torch.zeros(4, 2), torch.zeros(4, 1)),
        (torch.ones(4, 2), torch.zeros(4, 1)),
        RatioSettings(max_epochs=2),
        seed=0,
    )
    scorer = RatioScorer(ratio, BOX, ContextScaler.fit(draws.contexts))
    with pytest.raises(CheckpointError, match="model.feasibility: this sir checkpoint was fit without"):
        scorer.scoring(SIRSettings(feasibility=True))
    assert scorer.scoring(SIRSettings()).feasibility is None
