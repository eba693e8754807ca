"""A trained generator's draws weighed by the feasibility model (gandi.learn.generators.weighted_draws):
the weighted pick, the classifier saved beside the epochs' weights and loaded with them, and a
GAN weighed by it on a domain where most uniform draws are refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers.line_domain import LineDomain, line_experience
from helpers.searches import solved as solved_searches

from gandi.core.errors import CheckpointError
from gandi.learn.classifiers.feasibility import FeasibilityScorer, fit_feasibility
from gandi.learn.generators.gan import GANModule
from gandi.learn.generators.generator import GeneratorSampler
from gandi.learn.generators.weighted_draws import (
    FeasibilityWeighted,
    save_feasibility,
    weighted_choice,
    weighted_generator,
)
from gandi.learn.options import ArchSettings, FeasibilitySettings, GeneratorSettings, OptimSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.trainer import ShuffledBatches, Trainer
from gandi.plan.data import ActionScaler, ContextScaler, LabelledDraws, scalers_to_meta
from gandi.plan.experience import labelled_actions, labelled_draws

ARCH = ArchSettings("dense", 4, (32, 32), (32, 32), (32, 32), d_activation="leaky_relu")
STABLE = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)
EPOCHS = (30, 35, 40, 45)  # the GAN learns the line's steps between about epochs 30 and 45


def test_the_pick_follows_the_weights_and_is_uniform_where_they_are_all_zero():
    weights = np.array([[0.0, 1.0, 3.0], [0.0, 0.0, 0.0]])
    picks = np.array([weighted_choice(weights, np.random.default_rng(s)) for s in range(4000)])
    assert set(picks[:, 0]) == {1, 2} and abs((picks[:, 0] == 2).mean() - 0.75) < 0.03
    assert all(abs((picks[:, 1] == j).mean() - 1 / 3) < 0.03 for j in range(3))


def test_a_gan_weighed_by_the_feasibility_model_solves_more_and_one_weighed_by_a_flat_model_does_not(tmp_path):
    """The line refuses every step below 0.6 (80% of uniform draws). A GAN on the on-target
    steps, at the epochs it is learning them (30-45), plans with each epoch's checkpoint alone,
    weighed by P_hat (8 candidates per action, the classifier saved beside the checkpoints and
    loaded with them), and weighed by a P_hat fit on shuffled labels. Over the 4 epochs' 60
    searches each at 18 samples, P_hat must solve at least 40 more than the GAN alone
    (measured: 175 against 99); the flat model must not solve 20 more (101)."""
    domain = LineDomain(min_step=0.6)
    episodes = line_experience(domain, range(20))
    data, draws = labelled_actions(episodes), labelled_draws(episodes)
    assert draws is not None and draws.feasible.mean() < 0.35
    scaler = ActionScaler(domain.action_low, domain.action_high)
    contexts = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
    fast, spec = FeasibilitySettings(max_epochs=80, patience=10), ARCH.ratio(1, (1,))
    shuffled = LabelledDraws(
        draws.actions, draws.contexts, np.random.default_rng(0).permutation(draws.feasible), draws.episode
    )
    learned_dir, flat_dir = tmp_path / "learned", tmp_path / "flat"
    for folder, labelled in ((learned_dir, draws), (flat_dir, shuffled)):
        folder.mkdir()
        save_feasibility(
            folder, FeasibilityScorer(fit_feasibility(spec, labelled, scaler, contexts, fast, 0)[0], scaler, contexts)
        )
    rows = (
        torch.as_tensor(scaler.to_unit(data.on_actions), dtype=torch.float32),
        torch.as_tensor(contexts.apply(data.on_contexts), dtype=torch.float32),
    )
    torch.manual_seed(0)
    module = GANModule(ARCH.discriminator(1, (1,)), ARCH.generator(1, (1,)), STABLE, noise_seed=1)
    checkpoints = tmp_path / "checkpoints"
    meta = scalers_to_meta(scaler, contexts)
    Trainer(max_epochs=max(EPOCHS), seed=0, callbacks=[ModelCheckpoint(checkpoints, meta=meta)]).fit(
        module, ShuffledBatches(rows, 32)
    )
    weighed = GeneratorSettings(feasibility=True, feasibility_candidates=8)
    solved = {"gan": 0, "learned": 0, "flat": 0}
    for epoch in EPOCHS:
        path = checkpoints / f"epoch_{epoch:03d}.pt"
        for folder in (learned_dir, flat_dir):
            (folder / path.name).write_bytes(path.read_bytes())
        samplers = {
            "gan": weighted_generator(GeneratorSampler.from_checkpoint(path), GeneratorSettings()),
            "learned": weighted_generator(GeneratorSampler.from_checkpoint(learned_dir / path.name), weighed),
            "flat": weighted_generator(GeneratorSampler.from_checkpoint(flat_dir / path.name), weighed),
        }
        assert isinstance(samplers["learned"], FeasibilityWeighted) and isinstance(samplers["gan"], GeneratorSampler)
        for name, sampler in samplers.items():
            solved[name] += solved_searches(domain, sampler, samples=18)
    assert solved["learned"] >= solved["gan"] + 40, solved
    assert solved["flat"] < solved["gan"] + 20, solved


def test_weighing_a_generator_trained_without_the_model_is_refused_naming_the_key_and_the_file(tmp_path):
    module = GANModule(ARCH.discriminator(1, (1,)), ARCH.generator(1, (1,)), STABLE, noise_seed=1)
    meta = scalers_to_meta(ActionScaler(np.array([-1.0]), np.array([1.0])), ContextScaler.fit(np.zeros((4, 1))))
    rows = (torch.zeros(4, 1), torch.zeros(4, 1))
    Trainer(max_epochs=1, seed=0, callbacks=[ModelCheckpoint(tmp_path, meta=meta)]).fit(
        module, ShuffledBatches(rows, 4)
    )
    generator = GeneratorSampler.from_checkpoint(tmp_path / "epoch_001.pt")
    with pytest.raises(
        CheckpointError, match=r"model.feasibility: .*feasibility.pt is missing.*model.feasibility=false"
    ):
        weighted_generator(generator, GeneratorSettings(feasibility=True))
    assert weighted_generator(generator, GeneratorSettings()) is generator
