"""model=gan_weighted: GANDI's w_hat as a per-row weight in D's loss on the pool, no bootstrap.

Real training with fixed seeds: unit weights give the pool GAN bit for bit, the weights decide
where the generator puts its mass, and the model runs end to end on the toy and on bin packing.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers.cli import PIPELINE_BUDGET, SMALL

from gandi.config.settings import learn_settings
from gandi.learn.generators.weighted_gan import WeightedGANModule, weighted_gan_module, weighted_pool
from gandi.learn.registry import MODELS, gan_module
from gandi.learn.training.module_fit import TrainModuleFit
from gandi.learn.training.trainer import ShuffledBatches, Trainer, seed_everything
from gandi.learn.training_data import TargetInputs
from gandi.run.job import run


@pytest.fixture
def settings(compose_cfg):
    def _settings(*overrides: str):
        return learn_settings(compose_cfg("domain=toy_gmm", "model=gan_weighted", *overrides))

    return _settings


def test_the_registry_trains_the_weighted_module_on_the_weighted_pool():
    spec = MODELS["gan_weighted"]
    assert spec.targets is weighted_pool and spec.fit == TrainModuleFit(weighted_gan_module) and spec.trained


@pytest.mark.parametrize("optim", ["stable", "paper"])  # with and without the EMA generator
def test_unit_weights_reduce_to_the_pool_gan(settings, optim):
    learn = settings(f"optim={optim}")
    g = torch.Generator().manual_seed(5)
    real, context = torch.rand(300, 2, generator=g) * 2 - 1, torch.zeros(300, 0)  # 9 batches of 32 and one of 12
    seed_everything(0)
    gan = gan_module(learn, 2, (0,))
    seed_everything(0)
    weighted = weighted_gan_module(learn, 2, (0,))
    assert isinstance(weighted, WeightedGANModule)
    Trainer(max_epochs=10, seed=0).fit(gan, ShuffledBatches((real, context), 32))
    Trainer(max_epochs=10, seed=0).fit(weighted, ShuffledBatches((real, context, torch.ones(300)), 32))
    a, b = gan.state_dict(), weighted.state_dict()
    assert a.keys() == b.keys() and int(b["ema_updates"]) == (100 if optim == "stable" else 0)  # 10 epochs of 10 steps
    # bit for bit: the weights enter as a multiplication by 1.0 (measured: max difference 0.0)
    assert all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]
    assert torch.equal(gan.noise.get_state(), weighted.noise.get_state())
    # and the weights are not ignored: a non-uniform weighting moves the parameters
    # (measured: 0.022 largest change)
    seed_everything(0)
    reweighted = weighted_gan_module(learn, 2, (0,))
    w = torch.cat([torch.full((150,), 0.5), torch.full((150,), 1.5)])
    Trainer(max_epochs=10, seed=0).fit(reweighted, ShuffledBatches((real, context, w), 32))
    assert max(float((a[k].float() - v.float()).abs().max()) for k, v in reweighted.state_dict().items()) > 1e-3


def test_only_the_weights_ratios_within_a_batch_matter(settings):
    """D's real term is normalised by the batch's sum of weights: scaling every weight trains the
    same (measured: 6e-8 largest difference after 100 steps, float rounding)."""
    learn = settings()
    g = torch.Generator().manual_seed(5)
    real, context, w = torch.rand(300, 2, generator=g) * 2 - 1, torch.zeros(300, 0), torch.rand(300, generator=g) * 3
    states = []
    for scale in (1.0, 3.7, 0.01):
        seed_everything(0)
        module = weighted_gan_module(learn, 2, (0,))
        Trainer(max_epochs=10, seed=0).fit(module, ShuffledBatches((real, context, scale * w), 32))
        states.append(module.state_dict())
    for other in states[1:]:
        assert all(torch.allclose(states[0][k].float(), other[k].float(), atol=1e-6, rtol=0) for k in other)


def test_a_batch_of_zero_weights_leaves_the_discriminator_alone(settings):
    seed_everything(0)
    module = weighted_gan_module(settings(), 2, (0,))
    optimizers = module.configure_optimizers()
    d_before = {k: v.clone() for k, v in module.discriminator.state_dict().items()}
    g_before = {k: v.clone() for k, v in module.generator.state_dict().items()}
    out = module.training_step((torch.rand(8, 2), torch.zeros(8, 0), torch.zeros(8)), optimizers)
    assert all(torch.equal(v, d_before[k]) for k, v in module.discriminator.state_dict().items())
    assert not optimizers["d"].state  # no Adam step either: its moments would move D on the next batch
    assert any(not torch.equal(v, g_before[k]) for k, v in module.generator.state_dict().items())
    assert torch.isfinite(out["loss_d"]) and torch.isfinite(out["loss_g"])


@pytest.mark.parametrize("seed", [0, 1])
def test_the_generator_leaves_out_what_only_zero_weight_rows_show(settings, seed):
    """A 1-D pool, half of it at -0.5 and half at +0.5, one half with weight 0. Trained twice on
    the same rows, noise and batches, zero weights first on the right and then on the left: were
    the weights ignored, the two runs would be the same and one of them would put its mass on
    the zero-weight side (a pool GAN here collapses onto either cluster, or straddles both)."""
    learn = settings()
    g = torch.Generator().manual_seed(seed)
    n = 200
    real = torch.cat([-0.5 + 0.1 * torch.randn(n, 1, generator=g), 0.5 + 0.1 * torch.randn(n, 1, generator=g)])
    context = torch.zeros(2 * n, 0)
    keep_left = torch.cat([torch.full((n,), 2.0), torch.zeros(n)])  # mean 1 over the pool
    for weights, kept in ((keep_left, -0.5), (keep_left.flip(0), 0.5)):
        seed_everything(seed)
        module = weighted_gan_module(learn, 1, (0,))
        Trainer(max_epochs=20, seed=seed).fit(module, ShuffledBatches((real, context, weights), 32))
        samples = module.sample(torch.zeros(4000, 0), torch.Generator().manual_seed(0)).squeeze(1)
        # measured over seeds 0-5, both sides and both optimiser presets: 0.0000 of 4000 samples on
        # the zero-weight side; the mean within 0.012 (stable) of the kept cluster's
        on_zero_side = float((torch.sign(samples) != np.sign(kept)).float().mean())
        assert on_zero_side < 0.02, f"kept {kept}: {on_zero_side:.3f} of the samples on the zero-weight side"
        assert abs(float(samples.mean()) - kept) < 0.1, f"kept {kept}: mean {float(samples.mean()):.3f}"


def test_the_weighted_pool_is_the_whole_pool_with_mean_one_weights(settings, tmp_path):
    learn = settings("model.importance.max_epochs=200")
    g = torch.Generator().manual_seed(0)
    on = (0.3 * torch.randn(40, 2, generator=g), torch.zeros(40, 0))
    off = (torch.rand(400, 2, generator=g) * 2 - 1, torch.zeros(400, 0))
    inputs = TargetInputs(learn, on, off, tmp_path, logger=None)
    actions, contexts, weights = weighted_pool(inputs)
    assert torch.equal(actions, torch.cat([on[0], off[0]])) and contexts.shape == (440, 0)
    assert weights.shape == (440,) and weights.dtype == torch.float32 and bool((weights >= 0).all())
    assert float(weights.double().mean()) == pytest.approx(1.0, abs=1e-6)
    w_hat = inputs.ratio.weights(actions, contexts)
    assert torch.allclose(weights, w_hat / w_hat.double().mean().float(), rtol=1e-5)
    assert inputs.info["w_hat_pool_mean"] == pytest.approx(float(w_hat.double().mean()), abs=1e-4)
    assert 1 <= inputs.info["w_hat_ess"] <= 440 and "importance" in inputs.info
    # on-target rows (near 0) weigh more than the uniform off-target ones on average
    assert float(weights[:40].mean()) > float(weights[40:].mean())
    # a resumed run loads ratio.pt and gets the same weights
    again = weighted_pool(TargetInputs(learn, on, off, tmp_path, logger=None))
    assert (tmp_path / "ratio.pt").is_file() and torch.equal(again[2], weights)


def test_toy_end_to_end(compose_cfg, tmp_path):
    cfg = compose_cfg(*SMALL, "model=gan_weighted", "model.importance.max_epochs=200")  # SMALL: 3 epochs
    run(cfg, tmp_path)
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["model"] == "gan_weighted" and r["w_error"] is not None and r["w_error"] >= 0
    t = r["training"]
    assert 1 <= t["w_hat_ess"] <= t["n_train"] == 2030  # the pool, each row once
    assert t["generator_steps"] == 3 * 64 and t["steps_per_second"] > 0
    assert np.isfinite(r["distance_to_p"]) and 0 <= r["off_mode_fraction"] <= 1


def test_bin_packing_end_to_end(compose_cfg, tmp_path):
    cfg = compose_cfg(
        "domain=bin_packing",
        "model=gan_weighted",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=2",
        "eval.select_trials=2",
        "eval.select_every=1",
        PIPELINE_BUDGET,  # most searches solve at this budget: collecting the 2 episodes takes few
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    run(cfg, tmp_path / "run")
    r = json.loads((tmp_path / "run" / "results.json").read_text())
    assert r["model"] == "gan_weighted" and r["repetitions"] == 2 and 0 <= r["success_rate"] <= 1
    t = r["training"]
    assert t["n_train"] == t["n_on_target"] + t["n_off_target"] and 1 <= t["w_hat_ess"] <= t["n_train"]
    assert r["chosen_epoch"] in (1, 2)
