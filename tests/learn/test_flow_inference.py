"""The flow's numpy inverse (gandi.learn.generators.flow_inference): the same function as zuko's
``BoxFlow.inverse`` (to float32 rounding) for NSF and MAF flows of several sizes, with and without
context, at initialisation and after a few training steps, into the splines' identity tails; and
``FlowSampler`` runs it on CPU with the draws it made before."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import zuko
from torch import nn

from gandi.learn.generators.flow import BoxFlow, FlowSampler, FlowSpec
from gandi.learn.generators.flow_inference import LeanInverse, UnsupportedFlow
from gandi.plan.data import ActionScaler, ContextScaler

ATOL = 1e-4  # float32 rounding differs between the two (and between machines' kernels), not the function


def _flow(kind: str, d: int, context_shape: tuple[int, ...], trained: bool, seed: int = 0) -> BoxFlow:
    """A flow of 3 transforms of (32, 32); ``trained``: after a few steps of maximum likelihood
    on random data, of Adam's first step's size (lr times the gradient's sign) without
    torch.optim, whose first step imports torch._dynamo (most of a second)."""
    torch.manual_seed(seed)
    flow = BoxFlow(FlowSpec(d, context_shape, hidden=(32, 32), kind=kind))
    if trained:
        g = torch.Generator().manual_seed(seed)
        x = (0.6 * torch.rand(128, d, generator=g) - 0.1).clamp(-1, 1)  # off-centre: the fit moves the splines
        c = torch.randn(128, *context_shape, generator=g)
        for _ in range(10):
            flow.zero_grad()
            (-flow.log_prob(x, c).mean()).backward()
            with torch.no_grad():
                for p in flow.parameters():
                    if p.grad is not None:
                        p.sub_(3e-2 * p.grad.sign())
    return flow.eval()


def _noise(n: int, d: int, seed: int) -> np.ndarray:
    """Normal rows, and rows far in the tails (|z| up to 6, beyond the splines' bound of 5)."""
    z = np.random.default_rng(seed).standard_normal((n, d), dtype=np.float32)
    tails = np.array([-6.0, -5.5, -5.0, -4.9, 4.9, 5.0, 5.5, 6.0], dtype=np.float32)
    return np.concatenate([z, np.resize(tails, (len(tails), d)), np.resize(tails[::-1], (len(tails), d))])


def _zuko(flow: BoxFlow, z: np.ndarray, c: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return flow.inverse(torch.as_tensor(z), torch.as_tensor(c)).numpy()


@pytest.mark.parametrize("kind", ["nsf", "maf"])
@pytest.mark.parametrize("d", [1, 2, 4])
@pytest.mark.parametrize("context_shape", [(0,), (2, 3)])
def test_the_numpy_inverse_is_zukos(kind, d, context_shape):
    for trained in (False, True):
        flow = _flow(kind, d, context_shape, trained, seed=d)
        z = _noise(200, d, seed=d)
        c = np.random.default_rng(1).standard_normal((len(z), *context_shape)).astype(np.float32)
        lean, ref = LeanInverse.from_flow(flow)(z, c), _zuko(flow, z, c)
        assert lean.dtype == np.float32 and lean.shape == ref.shape
        np.testing.assert_allclose(lean, ref, rtol=0, atol=ATOL, err_msg=f"{kind} d={d} {context_shape} {trained}")
        assert np.abs(ref - np.tanh(z)).max() > 0.05  # the flow is not the identity
        assert np.all(np.abs(lean) <= 1.0)


def test_the_tails_are_the_identity_of_the_last_transform():
    """Beyond the bound the spline leaves a feature alone: a 1-D NSF of one transform without
    context is then tanh(z) exactly, on both sides."""
    torch.manual_seed(0)
    flow = BoxFlow(FlowSpec(1, (0,), transforms=1)).eval()
    z = np.array([[-6.0], [-5.01], [5.01], [6.0]], dtype=np.float32)
    np.testing.assert_allclose(LeanInverse.from_flow(flow)(z, None), np.tanh(z), atol=1e-7)
    np.testing.assert_allclose(_zuko(flow, z, np.zeros((4, 0), np.float32)), np.tanh(z), atol=1e-7)


def _sampler(kind: str = "nsf", seed: int = 3) -> FlowSampler:
    flow = _flow(kind, 2, (1,), trained=True, seed=seed)
    return FlowSampler(
        flow, ActionScaler(np.array([-1.0, 10.0]), np.array([2.0, 11.0])), ContextScaler.fit(np.eye(2)[:, :1])
    )


def _zuko_draws(sampler: FlowSampler, contexts: np.ndarray, seed: int) -> np.ndarray:
    lean, sampler.lean = sampler.lean, None  # the sampler's zuko path
    try:
        return sampler.sample_batch(contexts, np.random.default_rng(seed))
    finally:
        sampler.lean = lean


@pytest.mark.parametrize("kind", ["nsf", "maf"])
def test_the_sampler_draws_what_zukos_inverse_draws(kind):
    sampler = _sampler(kind)
    assert sampler.lean is not None
    contexts = np.repeat([[0.0], [1.0]], 500, axis=0)
    draws = sampler.sample_batch(contexts, np.random.default_rng(5))
    low, high = sampler.scaler.low, sampler.scaler.high
    assert draws.shape == (1000, 2) and np.all(draws >= low) and np.all(draws <= high)
    np.testing.assert_allclose(draws, _zuko_draws(sampler, contexts, 5), rtol=0, atol=ATOL * (high - low).max())
    np.testing.assert_array_equal(draws, sampler.sample_batch(contexts, np.random.default_rng(5)))
    assert sampler.sample_batch(np.zeros((0, 1)), np.random.default_rng(5)).shape == (0, 2)


def test_the_sampler_snapshots_the_weights():
    sampler, contexts = _sampler(), np.zeros((50, 1))
    with torch.no_grad():
        for p in sampler.flow.parameters():
            p.add_(0.3)
    assert not np.allclose(sampler.sample_batch(contexts, np.random.default_rng(0)), _zuko_draws(sampler, contexts, 0))
    sampler.snapshot_weights()
    np.testing.assert_allclose(
        sampler.sample_batch(contexts, np.random.default_rng(0)), _zuko_draws(sampler, contexts, 0), atol=1e-4
    )


def test_a_flow_it_does_not_reproduce_is_refused_and_sampled_with_zuko():
    flow = _flow("nsf", 2, (1,), trained=False)
    flow.flow = zuko.flows.NSF(2, 1, transforms=2, hidden_features=(8,), activation=nn.ELU)
    with pytest.raises(UnsupportedFlow, match="activation"):
        LeanInverse.from_flow(flow)
    sampler = FlowSampler(flow, ActionScaler(np.zeros(2), np.ones(2)))
    assert sampler.lean is None
    draws = sampler.sample_batch(np.zeros((10, 1)), np.random.default_rng(0))
    assert draws.shape == (10, 2) and np.all((draws >= 0) & (draws <= 1))
