"""Buffering and batching a learned sampler's network calls, in a real search."""

from __future__ import annotations

import numpy as np
import torch
from helpers.line_domain import LineDomain

from gandi.learn.generators.generator import BufferedSampler, GeneratorSampler
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import ArchSettings
from gandi.plan.data import ActionScaler
from gandi.plan.samplers import UniformMix, UniformSampler
from gandi.plan.search import Budget, search

ARCH = ArchSettings("dense", noise_dim=2, d_hidden=(16,), g_hidden=(16,), w_hidden=(16,))


class CountingGenerator(GeneratorSampler):
    """A real untrained generator over the line's steps that counts its network calls."""

    def __init__(self) -> None:
        torch.manual_seed(0)
        super().__init__(ConditionalNet(ARCH.generator(1, (1,))), ActionScaler(np.array([-1.0]), np.array([1.0])))
        self.calls = self.rows = 0

    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        self.calls, self.rows = self.calls + 1, self.rows + len(contexts)
        return super().sample_batch(contexts, rng)


def test_prefetch_fills_every_dry_context_in_one_call_and_sampling_then_uses_it():
    inner = CountingGenerator()
    sampler = BufferedSampler(inner, buffer_size=4, lookahead=8)
    contexts = [np.array([0.0]), np.array([1.0]), np.array([0.0]), np.array([2.0])]
    rng = np.random.default_rng(0)
    sampler.prefetch(contexts, 3, rng)
    assert (inner.calls, inner.rows) == (1, 12)  # three distinct contexts, four actions each
    assert not any(sampler.needs_refill(c, 3) for c in contexts)
    first = sampler.sample(np.array([1.0]), 3, rng)
    assert inner.calls == 1 and first.shape == (3, 1)
    assert sampler.needs_refill(np.array([1.0]), 3)  # one action left of four
    sampler.prefetch(contexts, 3, rng)
    assert (inner.calls, inner.rows) == (2, 16)  # only the dry context was refilled
    assert sampler.sample(np.array([1.0]), 5, rng).shape == (5, 1) and inner.calls == 2  # the left one + 4 new


def _search(lookahead: int, seed: int = 0):
    inner = CountingGenerator()
    domain = LineDomain()
    result = search(
        domain,
        domain.instance(0),
        BufferedSampler(inner, buffer_size=6, lookahead=lookahead),
        np.random.default_rng(seed),
        policy="bfs",
        budget=Budget(max_samples=300),
    )
    return result, inner


def test_lookahead_batches_a_breadth_first_search_into_fewer_calls_and_is_deterministic():
    plain, plain_inner = _search(lookahead=0)
    batched, batched_inner = _search(lookahead=16)
    again, _ = _search(lookahead=16)
    assert batched.stats.sampled_actions == plain.stats.sampled_actions
    assert batched_inner.calls * 3 < plain_inner.calls  # measured: several times fewer
    assert [n.state for n in again.nodes] == [n.state for n in batched.nodes]


def test_uniform_mix_draws_the_stated_share_from_the_uninformed_sampler():
    learned = UniformSampler(ActionScaler(np.array([10.0]), np.array([11.0])))  # told apart by their boxes
    uninformed = UniformSampler(ActionScaler(np.array([0.0]), np.array([1.0])))
    rng = np.random.default_rng(0)
    for share in (0.1, 0.5):
        mix = UniformMix(learned, uninformed, share)
        draws = np.concatenate([mix.sample(np.zeros(1), 3, rng) for _ in range(4000)])[:, 0]
        n = len(draws)
        bound = 4 * np.sqrt(n * share * (1 - share))  # 4 binomial standard deviations
        assert abs(np.sum(draws < 5) - share * n) < bound
        assert np.all((draws < 1) | (draws >= 10))  # every action is one sampler's
    assert np.all(UniformMix(learned, uninformed, 0.0).sample(np.zeros(1), 50, rng) >= 10)


def test_uniform_mix_keeps_the_learned_samplers_batching_in_a_search():
    inner = CountingGenerator()
    domain = LineDomain()
    buffered = BufferedSampler(inner, buffer_size=6, lookahead=16)
    uninformed = UniformSampler(ActionScaler(domain.action_low, domain.action_high))
    mixed = UniformMix(buffered, uninformed, 0.5)
    result = search(
        domain, domain.instance(0), mixed, np.random.default_rng(0), policy="bfs", budget=Budget(max_samples=300)
    )
    plain_calls = _search(lookahead=0)[1].calls
    assert mixed.lookahead == 16 and result.stats.sampled_actions > 0
    assert inner.calls * 3 < plain_calls  # the planner still prefetched through the mix


def test_uniform_sampler_draws_what_numpy_uniform_draws_and_leaves_the_stream_where_it_does():
    scaler = ActionScaler(np.array([0.03, -0.2, -np.pi]), np.array([0.11, 0.2, np.pi]))
    for seed in range(20):
        ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
        np.testing.assert_array_equal(
            UniformSampler(scaler).sample(np.zeros(0), 7, ours), numpys.uniform(scaler.low, scaler.high, size=(7, 3))
        )
        assert ours.random() == numpys.random()
