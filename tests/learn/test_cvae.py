"""The CVAE baseline (model=cvae): it learns a Gaussian and a conditional one, resumes exactly,
loads through the GAN's checkpoint path, and runs end to end on the toy and on bin packing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from gandi.core.errors import ConfigError
from gandi.learn.generators.cvae import CVAEModule, cvae_module, encoder_spec
from gandi.learn.options import ArchSettings, CVAESettings, OptimSettings
from gandi.learn.registry import MODELS, model_spec
from gandi.learn.settings import LearnSettings, TrainSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, TRAINER_FORMAT, load_checkpoint
from gandi.learn.training.module_fit import TrainModuleFit
from gandi.learn.training.trainer import ShuffledBatches, Trainer
from gandi.learn.training_data import on_target

ARCH = ArchSettings(
    "dense", noise_dim=4, d_hidden=(32, 32), g_hidden=(32, 32), w_hidden=(32, 32), d_activation="leaky_relu"
)
PAPER = OptimSettings("paper", 1e-3, 1e-3, (0.9, 0.999), None)


DEFAULT_OPTIONS = CVAESettings()


def _module(
    context_shape: tuple[int, ...] = (0,), options: CVAESettings = DEFAULT_OPTIONS, seed: int = 0
) -> CVAEModule:
    torch.manual_seed(seed)  # initial weights, as the pipeline seeds before building a module
    return CVAEModule(
        encoder_spec(ARCH, 1, context_shape), ARCH.generator(1, context_shape), PAPER, options, noise_seed=100 + seed
    )


def _train(module: CVAEModule, x: torch.Tensor, c: torch.Tensor, epochs: int, *extra: torch.Tensor) -> CVAEModule:
    Trainer(max_epochs=epochs, seed=1).fit(module, ShuffledBatches((x, c, *extra), batch_size=32))
    return module


def _samples(module: CVAEModule, context: torch.Tensor) -> np.ndarray:
    return module.sample(context, torch.Generator().manual_seed(1)).squeeze(1).numpy()


def _gaussian(n: int, mean: float | torch.Tensor, std: float, seed: int = 0) -> torch.Tensor:
    return mean + std * torch.randn(n, 1, generator=torch.Generator().manual_seed(seed))


# Measured (2000 rows, 30 epochs = 1890 steps, seeds 0-4): mean 0.289-0.310, std 0.087-0.092. The
# std sits below 0.1 by design: with only the decoder's mean sampled, a linear CVAE's sampled
# variance is var - decoder_std^2, i.e. 0.087 for decoder_std 0.05.
def _fits(samples: np.ndarray, mean: float, std: float, tol: float = 0.03) -> bool:
    return abs(samples.mean() - mean) < tol and abs(samples.std() - std) < tol


def test_learns_a_gaussians_mean_and_std():
    x = _gaussian(2000, 0.3, 0.1)
    untrained = _module()
    assert not _fits(_samples(untrained, torch.zeros(5000, 0)), 0.3, 0.1)  # the check can fail
    samples = _samples(_train(_module(), x, torch.zeros(2000, 0), epochs=30), torch.zeros(5000, 0))
    assert _fits(samples, 0.3, 0.1), (samples.mean(), samples.std())
    # and it can fail on the std alone: with "MSE + KL" (decoder variance 0.5 > the data's 0.01)
    # the posterior collapses and every sample lands near the mean (measured std 0.015)
    collapsed = _samples(
        _train(_module(options=CVAESettings(decoder_std=0.5**0.5)), x, torch.zeros(2000, 0), epochs=20),
        torch.zeros(5000, 0),
    )
    assert abs(collapsed.mean() - 0.3) < 0.03 and collapsed.std() < 0.05


def test_learns_a_gaussian_per_context():
    # The latent is left unused for a while here (every sample at its context's mean, std ~0.015
    # at 30 epochs) before the model starts to encode the spread: 80 epochs (5040 steps). Measured
    # (seeds 0-5): means within 0.015 of +-0.5, std 0.080-0.099.
    c = torch.where(torch.rand(2000, 1, generator=torch.Generator().manual_seed(5)) < 0.5, -1.0, 1.0)
    x = _gaussian(2000, 0.5 * c, 0.1)
    module = _train(_module((1,)), x, c, epochs=80)
    for value in (-1.0, 1.0):
        samples = _samples(module, torch.full((5000, 1), value))
        assert _fits(samples, 0.5 * value, 0.1), (value, samples.mean(), samples.std())


def test_row_weights_select_what_it_learns():
    # half the rows at -0.5 with weight 0, half at +0.5 with weight 1: only the second half counts
    x = torch.cat([_gaussian(1000, -0.5, 0.1, seed=1), _gaussian(1000, 0.5, 0.1, seed=2)])
    w = torch.cat([torch.zeros(1000), torch.ones(1000)])
    samples = _samples(_train(_module(), x, torch.zeros(2000, 0), 20, w), torch.zeros(5000, 0))
    assert abs(samples.mean() - 0.5) < 0.05 and np.mean(samples < 0) < 0.02


def _fit(ckpt_dir: Path, max_epochs: int) -> None:
    x = _gaussian(100, 0.3, 0.1)
    trainer = Trainer(max_epochs=max_epochs, seed=3, callbacks=[ModelCheckpoint(ckpt_dir)])
    trainer.fit(_module(), ShuffledBatches((x, torch.zeros(100, 0)), batch_size=32), resume_from=ckpt_dir / "last.pt")


def test_resume_equals_an_uninterrupted_run(tmp_path):
    _fit(tmp_path / "straight", 4)
    _fit(tmp_path / "resumed", 2)
    _fit(tmp_path / "resumed", 4)
    last = load_checkpoint(tmp_path / "resumed" / "last.pt", TRAINER_FORMAT)
    assert last["epoch"] == 4 and "noise" in last["rng"]["module"] and set(last["optimizers"]) == {"vae"}
    straight = load_checkpoint(tmp_path / "straight" / "last.pt", TRAINER_FORMAT)["module"]
    assert straight.keys() == last["module"].keys()  # encoder and decoder
    for k in straight:
        torch.testing.assert_close(straight[k], last["module"][k], rtol=0, atol=0)
    # the resumed epochs mattered: the weights moved between epoch 2 and 4
    e2 = load_checkpoint(tmp_path / "resumed" / "epoch_002.pt", GENERATOR_FORMAT)["generator"]
    e4 = load_checkpoint(tmp_path / "resumed" / "epoch_004.pt", GENERATOR_FORMAT)["generator"]
    assert any(not torch.equal(e2[k], e4[k]) for k in e2)


def test_registered_on_the_on_target_actions_with_the_configured_nets():
    spec = model_spec("cvae")
    assert spec.targets is on_target and spec.fit == TrainModuleFit(cvae_module) and "cvae" in MODELS
    settings = LearnSettings(model="cvae", arch=ARCH, optim=PAPER, train=TrainSettings(seed=7))
    module = cvae_module(settings, 3, (2,))
    assert module.decoder.spec == ARCH.generator(3, (2,))
    assert (module.encoder.spec.in_dim, module.encoder.spec.out_dim, module.encoder.spec.hidden) == (3, 8, (32, 32))
    assert module.sampling_generator is module.decoder
    exported = module.export_weights()
    assert (
        set(exported) == {"generator", "generator_spec"} and exported["generator_spec"] == module.decoder.spec.to_dict()
    )
    # the noise stream depends on the run's seed only
    again = cvae_module(settings, 3, (2,))
    assert torch.equal(torch.randn(5, generator=module.noise), torch.randn(5, generator=again.noise))


def test_the_conv_architecture_builds_and_steps():
    conv = ArchSettings(
        "conv", noise_dim=4, d_hidden=(32, 256, 32), g_hidden=(32, 32, 32), w_hidden=(32,), conv_filters=8
    )
    module = CVAEModule(encoder_spec(conv, 2, (6, 3)), conv.generator(2, (6, 3)), PAPER, noise_seed=0)
    out = module.training_step((torch.rand(8, 2), torch.randn(8, 6, 3)), module.configure_optimizers())
    assert set(out) == {"loss", "mse", "kl"} and all(torch.isfinite(v) for v in out.values())


@pytest.mark.parametrize(
    "options, key",
    [({"beta": 0.0}, "model.beta"), ({"decoder_std": -1.0}, "model.decoder_std"), ({"latent": 3}, "model.latent")],
)
def test_bad_options_are_named(options, key):
    with pytest.raises(ConfigError, match=key):
        CVAESettings.from_options({"name": "cvae", **options})


def test_options_from_the_model_group():
    assert CVAESettings.from_options({"name": "cvae", "beta": 0.5}) == CVAESettings(beta=0.5)


def test_mismatched_nets_are_refused():
    with pytest.raises(ValueError, match="does not fit decoder"):
        CVAEModule(ARCH.discriminator(1, (0,)), ARCH.generator(1, (0,)), PAPER)


def test_toy_end_to_end(compose_cfg, tmp_path):
    from gandi.run.job import run

    run(compose_cfg("domain=toy_gmm", "model=cvae", "train.max_epochs=3"), tmp_path)
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["model"] == "cvae" and np.isfinite(r["distance_to_p"]) and r["training"]["epochs"] == 3
    checkpoint = sorted((tmp_path / "checkpoints").glob("epoch_*.pt"))[-1]
    samples = model_spec("cvae").load_sampler(str(checkpoint), "cpu").sample(np.zeros(0), 50, np.random.default_rng(0))
    assert samples.shape == (50, 2) and np.all(np.isfinite(samples))


def test_bin_packing_end_to_end(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing",
        "model=cvae",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=2",
        "eval.select_trials=2",
        "eval.select_every=1",
        "planner.budget.max_samples=50",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "train.histograms=false",
    )
    run(cfg, tmp_path / "run")
    r = json.loads((tmp_path / "run" / "results.json").read_text())
    assert r["model"] == "cvae" and r["repetitions"] == 2 and 0.0 <= r["success_rate"] <= 1.0
    assert r["training"]["n_train"] == r["training"]["n_on_target"] > 0 and r["training"]["epochs"] == 2
