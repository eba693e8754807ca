"""Architectures: shapes, conditioning, the appendix's conv stack, and context-shape errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from gandi.data import ActionScaler
from gandi.errors import ConfigError
from gandi.nets import ArchConfig, ConditionalNet
from gandi.samplers import GeneratorSampler

DENSE = ArchConfig("dense", noise_dim=4, d_hidden=(64, 64), g_hidden=(64, 64), w_hidden=(64, 64))
CONV = ArchConfig("conv", noise_dim=4, d_hidden=(32, 256, 32), g_hidden=(32, 32, 32), w_hidden=(32, 32, 32))


@pytest.mark.parametrize("context_shape", [(0,), (2,), (10, 2)])
def test_dense_nets_take_any_context(context_shape):
    c = torch.randn(5, *context_shape)
    assert ConditionalNet(DENSE.discriminator(3, context_shape))(torch.randn(5, 3), c).shape == (5, 1)
    assert ConditionalNet(DENSE.generator(3, context_shape))(torch.randn(5, 4), c).shape == (5, 3)
    assert ConditionalNet(DENSE.ratio(3, context_shape))(torch.randn(5, 3), c).shape == (5, 1)


@pytest.mark.parametrize("context_shape", [(10, 2), (5, 3), (1, 2)])
def test_conv_stack_follows_the_appendix(context_shape):
    d = ConditionalNet(CONV.discriminator(4, context_shape))
    convs = [m for m in d.context.modules() if isinstance(m, torch.nn.Conv2d)]
    assert [tuple(m.kernel_size) for m in convs] == [(2, 2), (2, 2), (3, 1), (3, 1)]
    assert [tuple(m.stride) for m in convs] == [(2, 1), (2, 1), (1, 1), (1, 1)]
    assert all(m.out_channels == 256 for m in convs)
    dense = [m.out_features for m in d.head if isinstance(m, torch.nn.Linear)]
    assert dense == [32, 256, 32, 1]
    g = ConditionalNet(CONV.generator(4, context_shape))
    assert [m.out_features for m in g.head if isinstance(m, torch.nn.Linear)] == [32, 32, 32, 4]
    assert g(torch.randn(7, 4), torch.randn(7, *context_shape)).shape == (7, 4)


def test_output_depends_on_context():
    torch.manual_seed(0)
    g = ConditionalNet(CONV.generator(2, (10, 2)))
    z = torch.randn(1, 4).repeat(2, 1)
    c = torch.randn(2, 10, 2)
    out = g(z, c)
    assert not torch.allclose(out[0], out[1])


def test_shared_contexts_are_encoded_once_with_the_same_outputs_and_gradients():
    torch.manual_seed(1)
    d = ConditionalNet(CONV.discriminator(4, (6, 2)))
    x, c = torch.randn(12, 4), torch.randn(3, 6, 2).repeat(4, 1, 1)  # 12 rows, 3 distinct contexts
    calls = []
    first_conv = next(m for m in d.context.modules() if isinstance(m, torch.nn.Conv2d))
    hook = first_conv.register_forward_hook(lambda m, args, out: calls.append(out.shape[0]))
    batched = d(x, c)
    batched.sum().backward()
    grads = [p.grad.clone() for p in d.parameters()]
    d.zero_grad()
    one_by_one = torch.cat([d(x[i:i + 1], c[i:i + 1]) for i in range(12)])
    one_by_one.sum().backward()
    hook.remove()
    assert calls[0] == 3  # the batched call encoded 3 contexts, not 12
    torch.testing.assert_close(batched, one_by_one, rtol=1e-5, atol=1e-6)
    for g, p in zip(grads, d.parameters()):
        torch.testing.assert_close(g, p.grad, rtol=1e-4, atol=1e-6)


def test_glorot_init_zeroes_biases_and_draws_weights_uniformly_within_the_glorot_bound():
    """Glorot-uniform: U(-b, b) with b = sqrt(6 / (fan_in + fan_out)), the fans counted over the
    kernel's receptive field for a conv layer, so the weights' std is b / sqrt(3)."""
    torch.manual_seed(0)
    glorot = ArchConfig("conv", noise_dim=32, d_hidden=(32, 256, 32), g_hidden=(32, 32, 32), w_hidden=(32, 32, 32),
                        init="glorot")
    net = ConditionalNet(glorot.generator(4, (10, 2)))
    layers = [m for m in net.modules() if isinstance(m, (torch.nn.Linear, torch.nn.Conv2d))]
    assert len(layers) == 4 + 4  # the conv stack and the head
    for m in layers:
        out_channels, in_channels, *kernel = m.weight.shape
        receptive = math.prod(kernel)
        bound = (6.0 / ((in_channels + out_channels) * receptive)) ** 0.5
        assert torch.all(m.bias == 0) and m.weight.abs().max() <= bound
        assert m.weight.abs().max() > 0.9 * bound  # drawn across the whole bound
        if m.weight.numel() >= 1000:
            assert m.weight.std().item() == pytest.approx(bound / 3 ** 0.5, rel=0.05)
    default = ConditionalNet(CONV.generator(4, (10, 2)))
    assert any(torch.any(m.bias != 0) for m in default.modules() if isinstance(m, torch.nn.Linear))
    spec = glorot.generator(4, (10, 2))
    assert type(spec).from_dict(spec.to_dict()) == spec


def test_conv_needs_a_matrix_context():
    with pytest.raises(ConfigError, match=r"arch=conv.*domain.context_shape"):
        ConditionalNet(CONV.generator(2, (0,)))


def test_sampler_rejects_a_context_of_the_wrong_shape():
    sampler = GeneratorSampler(ConditionalNet(DENSE.generator(2, (3,))), ActionScaler(np.zeros(2), np.ones(2)))
    assert sampler.sample(np.zeros(3), 5, np.random.default_rng(0)).shape == (5, 2)
    with pytest.raises(ValueError, match=r"context has shape \(4,\), expected \(3,\).*domain.context_shape"):
        sampler.sample(np.zeros(4), 5, np.random.default_rng(0))


def test_sampler_is_reproducible_from_its_rng_and_stays_in_scale():
    torch.manual_seed(0)
    scaler = ActionScaler(np.array([-1.0, 0.0]), np.array([1.0, 10.0]))
    sampler = GeneratorSampler(ConditionalNet(DENSE.generator(2, (0,))), scaler)
    a = sampler.sample(np.zeros(0), 50, np.random.default_rng(3))
    b = sampler.sample(np.zeros(0), 50, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(scaler.from_unit(scaler.to_unit(a)), a, atol=1e-12)
