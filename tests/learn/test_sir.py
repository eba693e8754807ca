"""model=sir: uninformed candidates resampled by the importance ratio (gandi/learn/ratio/resampling.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers.cli import PIPELINE_BUDGET, ROOT, gandi_cli
from helpers.dead_end_domain import DeadEndDomain
from helpers.searches import solved as solved_searches

from gandi.core.errors import ConfigError
from gandi.learn.options import ArchSettings, RatioSettings, SIRSettings
from gandi.learn.ratio.importance import fit_ratio
from gandi.learn.ratio.resampling import AUTO_EXPANSIONS_CAP, RatioScorer, ResamplingSampler, pick, pick_rows
from gandi.plan.data import ActionScaler, ContextScaler
from gandi.plan.experience import Episode, labelled_actions
from gandi.plan.samplers import UniformSampler
from gandi.plan.search import Budget, search

UNIT = UniformSampler(ActionScaler(np.array([0.0]), np.array([1.0])))


def ks_distance(draws: np.ndarray, cdf) -> float:
    """Kolmogorov-Smirnov statistic of 1-D ``draws`` against the distribution function ``cdf``."""
    x = np.sort(draws)
    n = len(x)
    f = cdf(x)
    return float(max(np.max(np.arange(1, n + 1) / n - f), np.max(f - np.arange(n) / n)))


def test_draws_follow_the_proposal_times_the_ratio():
    """Uniform on [0, 1] times w(a) = 2a is the density 2a, whose distribution function is a^2.
    With M = 64 candidates the resampling bias is about 1/M in density, and the KS statistic of
    4000 draws has a 95% point of 0.0215: 0.03 allows both. Uniform draws sit 0.25 away."""
    sampler = ResamplingSampler(UNIT, lambda context, a: 2.0 * a[:, 0], SIRSettings(candidates=64))
    rng = np.random.default_rng(0)
    draws = np.concatenate([sampler.sample(np.zeros(0), 1, rng)[:, 0] for _ in range(4000)])
    assert ks_distance(draws, lambda a: a**2) < 0.03
    assert ks_distance(draws, lambda a: a) > 0.1  # the weights matter: not the proposal's own distribution
    assert sampler.fallbacks == 0


def test_a_lower_temperature_concentrates_the_draws():
    rng = np.random.default_rng(1)

    def mean_draw(temperature: float) -> float:
        s = ResamplingSampler(UNIT, lambda c, a: 2.0 * a[:, 0], SIRSettings(candidates=16, temperature=temperature))
        return float(np.mean([s.sample(np.zeros(0), 1, rng)[0, 0] for _ in range(1000)]))

    assert mean_draw(0.25) > mean_draw(1.0) + 0.1


def test_top_returns_the_k_best_candidates():
    sampler = ResamplingSampler(UNIT, lambda c, a: a[:, 0], SIRSettings(candidates=8, select="top"))
    rng, again = np.random.default_rng(2), np.random.default_rng(2)
    chosen = sampler.sample(np.zeros(0), 3, rng)
    candidates = UNIT.sample(np.zeros(0), 24, again)
    assert np.array_equal(chosen[:, 0], np.sort(candidates[:, 0])[::-1][:3])
    assert np.array_equal(pick(np.array([0.1, 0.9, 0.5, 0.9]), 2, "top", 1.0, rng), [1, 3])  # ties: earlier first


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf, -1.0])
@pytest.mark.parametrize("per_call", [1, 8])
def test_weights_without_a_positive_finite_value_fall_back_to_uninformed_draws(bad, per_call):
    """The expansion gets its first k candidates; fallbacks counts the expansions scored so."""
    sampler = ResamplingSampler(
        UNIT, lambda c, a: np.full(len(a), bad), SIRSettings(candidates=8, expansions_per_call=per_call)
    )
    chosen = sampler.sample(np.zeros(0), 3, np.random.default_rng(3))
    assert np.array_equal(chosen, UNIT.sample(np.zeros(0), 24, np.random.default_rng(3))[:3])
    assert (sampler.fallbacks, sampler.calls) == (per_call, 1)


def test_fewer_positive_weights_than_k_are_all_kept_and_the_rest_drawn_uniformly():
    weights = np.zeros(24)
    weights[[5, 17]] = [0.3, np.nan]  # one positive weight, one not finite
    for seed in range(20):
        idx = pick(weights, 3, "sample", 1.0, np.random.default_rng(seed))
        assert len(set(idx.tolist())) == 3 and idx[0] == 5
    assert pick(np.zeros(24), 3, "sample", 1.0, np.random.default_rng(0)) is None
    # a temperature that overflows the powers still draws by the weights' order
    assert set(pick(np.array([1e-3, 0.5, 0.9, 1e-4]), 2, "sample", 1e-4, np.random.default_rng(0))) == {1, 2}


def test_the_settings_refuse_bad_values_naming_the_key():
    with pytest.raises(ConfigError, match=r"model\.candidates"):
        SIRSettings(candidates=0)
    with pytest.raises(ConfigError, match=r"model\.temperature"):
        SIRSettings(temperature=float("nan"))
    with pytest.raises(ConfigError, match=r"model\.select"):
        SIRSettings(select="best")
    with pytest.raises(ConfigError, match=r"model\.cadidates: not a key of model=sir"):
        SIRSettings.from_options({"cadidates": 8})


def _dead_end_experience(domain: DeadEndDomain, seeds: range):
    episodes = []
    for seed in seeds:
        result = search(
            domain,
            domain.instance(seed),
            UNIT,
            np.random.default_rng(seed),
            k=3,
            policy="dfs",
            budget=Budget(max_samples=300),
            reconsider_penalty=1.0,
        )
        if result.success:
            episodes.append(Episode.from_search(seed, domain.omega(domain.instance(seed)), np.zeros(1), result))
    return labelled_actions(episodes)


def test_on_the_dead_end_domain_sir_solves_more_than_uniform_at_the_same_budget():
    """Each step's action is a dead end below 0.6 (60% of uniform draws). A ratio fit on 20
    uniform episodes should steer the draws above it: over 60 instances at a budget of 30
    samples, uniform solves about a third and sir must solve at least 20 more."""
    domain = DeadEndDomain(length=4, trap_below=0.6)
    data = _dead_end_experience(domain, range(20))
    assert data.n_off > data.n_on > 0
    scaler = ActionScaler(domain.action_low, domain.action_high)
    contexts = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
    tensors = [
        (
            torch.as_tensor(scaler.to_unit(a), dtype=torch.float32),
            torch.as_tensor(contexts.apply(c), dtype=torch.float32),
        )
        for a, c in ((data.on_actions, data.on_contexts), (data.off_actions, data.off_contexts))
    ]
    spec = ArchSettings("dense", 4, (16,), (16,), (32, 32)).ratio(1, (1,))
    ratio, _ = fit_ratio(spec, tensors[0], tensors[1], RatioSettings(alpha=0.1, max_epochs=2000), seed=0)
    sir = ResamplingSampler(UNIT, RatioScorer(ratio, scaler, contexts), SIRSettings())
    solved = {}
    for name, sampler in (("uniform", UNIT), ("sir", sir)):
        solved[name] = solved_searches(
            domain, sampler, samples=30, seeds=range(100, 160), policy="dfs", reconsider_penalty=1.0
        )
    assert solved["sir"] >= solved["uniform"] + 20, solved


def test_sir_trains_its_ratio_and_plans_without_selection_through_the_cli(tmp_path):
    gandi_cli(
        f"hydra.run.dir={tmp_path / 'run'}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=bin_packing",
        "model=sir",
        "train.episodes=3",
        "eval.repetitions=4",
        "model.importance.max_epochs=50",
        PIPELINE_BUDGET,
        cwd=ROOT,
    )
    run = tmp_path / "run"
    r = json.loads((run / "results.json").read_text())
    assert r["model"] == "sir" and r["repetitions"] == 4 and "chosen_epoch" not in r and "selection" not in r
    assert r["training"]["generator_steps"] == 0 and 0 < r["training"]["w_hat_ess_share"] <= 1
    assert r["training"]["importance"]["epochs"] <= 50
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["ratio.pt", "sir.pt"]
    assert "context: state" in (run / "config_resolved.yaml").read_text()
    scorer = RatioScorer.from_checkpoint(run / "checkpoints" / "sir.pt")
    assert scorer.context_shape == (26,)  # conditioned on the state (model.domain_context)


def test_batched_expansions_draw_from_the_same_distribution():
    """Eight expansions' candidates drawn and scored in one call (model.expansions_per_call):
    each expansion's draws still follow uniform times w(a) = 2a, within the KS bound above."""
    calls = []

    def scorer(context, a):
        calls.append(len(a))
        return 2.0 * a[:, 0]

    sampler = ResamplingSampler(UNIT, scorer, SIRSettings(candidates=64, expansions_per_call=8))
    rng = np.random.default_rng(1)
    draws = np.concatenate([sampler.sample(np.zeros(0), 1, rng)[:, 0] for _ in range(4000)])
    assert ks_distance(draws, lambda a: a**2) < 0.03
    assert len(calls) == 500 and set(calls) == {8 * 64}


def test_lookahead_scores_the_queued_nodes_in_one_call_and_serves_each_its_own():
    """prefetch fills every dry context in one call of the scorer's ``many``; each context then
    gets candidates scored at that context (here w is 1 only where a lies in the context's half)."""

    class HalfScorer:
        def __init__(self):
            self.batches = []

        def __call__(self, context, a):
            return self.many(context[None], a[None])[0]

        def many(self, contexts, actions):
            self.batches.append(len(contexts))
            return ((actions[..., 0] > 0.5) == (contexts[:, :1] > 0)).astype(float)

    scorer = HalfScorer()
    sampler = ResamplingSampler(UNIT, scorer, SIRSettings(candidates=16, expansions_per_call=2), lookahead=4)
    rng = np.random.default_rng(2)
    high, low = np.array([1.0], np.float32), np.array([-1.0], np.float32)
    assert sampler.needs_refill(high, 3)
    sampler.prefetch([high, low, high], 3, rng)
    assert scorer.batches == [2] and not sampler.needs_refill(low, 3)
    assert np.all(sampler.sample(high, 3, rng) > 0.5) and np.all(sampler.sample(low, 3, rng) <= 0.5)
    assert np.all(sampler.sample(high, 3, rng) > 0.5)  # its second expansion, from the same call
    assert sampler.needs_refill(high, 3) and scorer.batches == [2]
    sampler.sample(high, 3, rng)
    assert scorer.batches == [2, 1]


def test_pick_rows_agrees_with_pick_on_every_kind_of_row():
    rng = np.random.default_rng(0)
    w = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 3.0, 0.0, 1.0], [1.0, 2.0, 3.0, 4.0], [np.nan, 1.0, 1.0, 1.0]])
    top = pick_rows(w, 2, "top", 1.0, rng)
    assert top[0] is None and [list(t) for t in top[1:]] == [[1, 3], [3, 2], [1, 2]]
    sampled = pick_rows(w, 2, "sample", 0.5, rng)
    assert sampled[0] is None and sorted(sampled[1]) == [1, 3] and 0 not in sampled[3]
    counts = np.zeros(4)
    for _ in range(2000):
        counts[pick_rows(w[2:3], 1, "sample", 1.0, rng)[0][0]] += 1
    np.testing.assert_allclose(counts / 2000, [0.1, 0.2, 0.3, 0.4], atol=0.04)  # ~4 sigma of 2000 draws


def test_null_expansions_per_call_scores_as_many_expansions_as_a_node_gets_on_average():
    """A node expanded once per visit (BFS) is scored one expansion at a time; one node expanded
    again and again (a backtracking DFS) gets ever larger calls, capped at AUTO_EXPANSIONS_CAP."""
    sizes = []

    def scorer(context, a):
        sizes.append(len(a) // 24)
        return np.ones(len(a))

    sampler = ResamplingSampler(UNIT, scorer, SIRSettings(candidates=8))
    rng = np.random.default_rng(0)
    for i in range(20):
        sampler.sample(np.array([float(i)]), 3, rng)
    assert sizes == [1] * 20
    sizes.clear()
    sampler = ResamplingSampler(UNIT, scorer, SIRSettings(candidates=8))
    for _ in range(200):
        sampler.sample(np.array([-1.0]), 3, rng)
    assert max(sizes) == AUTO_EXPANSIONS_CAP and sum(sizes) >= 200 and len(sizes) < 200 / 6


@pytest.fixture()
def dead_end_generator(tmp_path) -> str:
    """An untrained (seeded) generator for DeadEndDomain, saved as the Trainer saves one."""
    from gandi.learn.generators.gan import GANModule
    from gandi.learn.options import OptimSettings
    from gandi.learn.training.checkpoint import GENERATOR_FORMAT, save_checkpoint

    torch.manual_seed(0)
    arch = ArchSettings("dense", noise_dim=2, d_hidden=(8,), g_hidden=(8,), w_hidden=(8,))
    module = GANModule(
        arch.discriminator(1, (1,)), arch.generator(1, (1,)), OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None)
    )
    path = tmp_path / "epoch_001.pt"
    meta = {"action_low": [0.0], "action_high": [1.0], "context_mean": [0.0], "context_std": [1.0]}
    save_checkpoint(path, {"epoch": 1, "global_step": 1, "meta": meta, **module.export_weights()}, GENERATOR_FORMAT)
    return str(path)


def test_a_generator_proposal_resamples_the_generators_draws(dead_end_generator):
    """With model.generator set the candidates are that GAN's: under equal weights, top
    keeps the first k of them, which are the generator's own first draws."""
    from gandi.learn.generators.generator import BufferedSampler, GeneratorSampler
    from gandi.learn.ratio.resampling import resampling_planning_sampler

    options = SIRSettings(generator=dead_end_generator, select="top", expansions_per_call=1)
    sampler = resampling_planning_sampler(DeadEndDomain(), lambda c, a: np.ones(len(a)), options)
    context = np.zeros(1, np.float32)
    chosen = sampler.sample(context, 3, np.random.default_rng(5))
    generator = BufferedSampler(GeneratorSampler.from_checkpoint(dead_end_generator), 256)
    np.testing.assert_array_equal(chosen, generator.sample(context, 24, np.random.default_rng(5))[:3])
    uniform = resampling_planning_sampler(
        DeadEndDomain(), lambda c, a: np.ones(len(a)), SIRSettings(select="top", expansions_per_call=1)
    )
    assert not np.array_equal(uniform.sample(context, 3, np.random.default_rng(5)), chosen)


@pytest.mark.parametrize("generator", ["x.pt", "/no/such.pt"])
def test_a_generator_proposal_needs_its_checkpoint(generator):
    with pytest.raises(ConfigError, match="^model.generator: no such checkpoint file"):
        SIRSettings.from_options({"generator": generator})


class CountingSampler:
    """The uniform sampler, counting what it is asked to draw."""

    def __init__(self, inner: UniformSampler):
        self.inner, self.drawn = inner, 0

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        self.drawn += k
        return self.inner.sample(context, k, rng)


@pytest.mark.parametrize("per_call", [1, None])
def test_sir_is_charged_the_k_actions_it_returns_not_the_m_k_candidates_it_draws(per_call):
    """The equal-samples convention: an expansion costs k sampled actions of the budget, while
    sir draws M x k uninformed candidates for it (more with expansions scored ahead), uncharged."""
    domain, k, m = DeadEndDomain(length=4, trap_below=0.6), 3, 8
    proposal = CountingSampler(UNIT)
    sir = ResamplingSampler(
        proposal, lambda c, a: 1.0 + a[:, 0], SIRSettings(candidates=m, expansions_per_call=per_call)
    )
    result = search(
        domain,
        domain.instance(3),
        sir,
        np.random.default_rng(0),
        k=k,
        policy="dfs",
        budget=Budget(max_samples=60),
        reconsider_penalty=1.0,
    )
    s = result.stats
    assert s.sampled_actions == k * s.expansions and s.expansions > 1
    if per_call == 1:
        assert proposal.drawn == m * k * s.expansions
    else:
        assert proposal.drawn >= m * k * s.expansions
