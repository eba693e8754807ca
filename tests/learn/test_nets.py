"""Architectures: shapes, conditioning, the appendix's conv stack, and context-shape errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from gandi.core.errors import ConfigError
from gandi.learn.generators.generator import GeneratorSampler
from gandi.learn.nets import ConditionalNet, ConvContext, distinct_rows
from gandi.learn.options import ArchSettings
from gandi.plan.data import ActionScaler

DENSE = ArchSettings("dense", noise_dim=4, d_hidden=(64, 64), g_hidden=(64, 64), w_hidden=(64, 64))
CONV = ArchSettings("conv", noise_dim=4, d_hidden=(32, 256, 32), g_hidden=(32, 32, 32), w_hidden=(32, 32, 32))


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
    features = d.context.features
    d.context.features = lambda c, weights: calls.append(c.shape[0]) or features(c, weights)
    batched = d(x, c)
    batched.sum().backward()
    grads = [p.grad.clone() for p in d.parameters()]
    d.zero_grad()
    one_by_one = torch.cat([d(x[i : i + 1], c[i : i + 1]) for i in range(12)])
    one_by_one.sum().backward()
    assert calls[0] == 3  # the batched call encoded 3 contexts, not 12
    torch.testing.assert_close(batched, one_by_one, rtol=1e-5, atol=1e-6)
    for g, p in zip(grads, d.parameters()):
        torch.testing.assert_close(g, p.grad, rtol=1e-4, atol=1e-6)


def _torch_conv_stack(enc: ConvContext, c: torch.Tensor) -> torch.Tensor:
    """The appendix's stack run by the encoder's own ``nn.Conv2d`` modules and torch's pooling."""
    same_2x2 = lambda h: F.pad(h, (0, 1, 0, h.shape[-2] % 2))  # noqa: E731
    h = enc.act(enc.conv1(same_2x2(c.unsqueeze(1))))
    h = enc.act(enc.conv2(same_2x2(F.max_pool2d(h, (2, 1), ceil_mode=True))))
    h = F.max_pool2d(h, (2, 1), ceil_mode=True)
    return enc.act(enc.conv4(enc.act(enc.conv3(h)))).flatten(1)


@pytest.mark.parametrize("context_shape", [(10, 2), (1, 1), (3, 2), (9, 3), (18, 3), (7, 5)])
def test_channels_last_conv_stack_equals_torch_convolutions_forward_and_backward(context_shape):
    torch.manual_seed(0)
    enc = ConvContext(context_shape, 16, "leaky_relu")
    c = torch.randn(9, *context_shape)
    ours = enc.features(c, dict(enc.named_parameters()))
    (ours**2).sum().backward()
    ours_grads = [p.grad.clone() for p in enc.parameters()]
    enc.zero_grad()
    reference = _torch_conv_stack(enc, c)
    (reference**2).sum().backward()
    assert ours.shape == (9, enc.out_dim)
    torch.testing.assert_close(ours, reference, rtol=1e-5, atol=1e-6)
    for mine, p in zip(ours_grads, enc.parameters()):
        torch.testing.assert_close(mine, p.grad, rtol=1e-4, atol=1e-5)


def test_distinct_rows_per_batch_keep_first_occurrences_in_order():
    a = torch.tensor([[1.0, 2], [3, 4], [1, 2], [5, 6], [3, 4]])
    first, inverse, count = distinct_rows(a)
    assert count == 3 and first.tolist() == [0, 1, 3] and inverse.tolist() == [0, 1, 0, 2, 1]
    first, inverse, count = distinct_rows(torch.stack([a, a[[0] * 5]]))  # two batches: 3 and 1 distinct rows
    assert count == 3 and first[0].tolist() == [0, 1, 3] and first[1, 0] == 0 and inverse[1].tolist() == [0] * 5
    first, inverse, count = distinct_rows(torch.tensor([[float("nan")], [1.0], [float("nan")]]))
    assert count == 3 and inverse.tolist() == [0, 1, 2]  # NaN equals nothing, not even itself


def test_stacked_weights_encode_each_seed_with_its_own():
    torch.manual_seed(0)
    encoders = [ConvContext((6, 2), 8, "relu") for _ in range(3)]
    stacked = {
        name: torch.stack([dict(e.named_parameters())[name] for e in encoders])
        for name, _ in encoders[0].named_parameters()
    }
    c = torch.randn(3, 4, 6, 2)[:, [0, 1, 0, 2, 3, 3]]  # per seed 6 rows over 4 distinct contexts
    c[1, :] = c[1, 0]  # seed 1: one distinct context
    together = encoders[0].forward_with(c, stacked)
    for i, e in enumerate(encoders):
        torch.testing.assert_close(together[i], _torch_conv_stack(e, c[i]), rtol=1e-5, atol=1e-6)


def test_glorot_init_zeroes_biases_and_draws_weights_uniformly_within_the_glorot_bound():
    """Glorot-uniform: U(-b, b) with b = sqrt(6 / (fan_in + fan_out)), the fans counted over the
    kernel's receptive field for a conv layer, so the weights' std is b / sqrt(3)."""
    torch.manual_seed(0)
    glorot = ArchSettings(
        "conv", noise_dim=32, d_hidden=(32, 256, 32), g_hidden=(32, 32, 32), w_hidden=(32, 32, 32), init="glorot"
    )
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
            assert m.weight.std().item() == pytest.approx(bound / 3**0.5, rel=0.05)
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


def test_the_config_check_knows_the_kinds_of_the_context_encoders_and_no_other(monkeypatch):
    from gandi.learn.nets import CONTEXT_ENCODERS
    from gandi.learn.options import CONTEXT_KINDS

    assert list(CONTEXT_ENCODERS) == CONTEXT_KINDS == ["dense", "conv"]
    with monkeypatch.context() as patched:
        patched.setitem(CONTEXT_ENCODERS, "mean_pose", CONTEXT_ENCODERS["dense"])
        assert CONTEXT_KINDS == ["dense", "conv", "mean_pose"]
    assert CONTEXT_KINDS == ["dense", "conv"]


def test_the_nets_build_every_activation_the_settings_accept_and_no_other():
    from gandi.learn.nets import ACTIVATION_MODULES
    from gandi.learn.options import ACTIVATIONS, NetSpec

    assert set(ACTIVATION_MODULES) == set(ACTIVATIONS)
    with pytest.raises(ConfigError, match=r"^arch\.activation: must be one of \['relu'"):
        NetSpec("dense", 2, 1, (2,), (8,), activation="swish")  # a checkpoint's spec is checked too
