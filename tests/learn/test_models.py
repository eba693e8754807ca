"""The model registry: training, evaluation and the config check read one table, so a new
sampler is one entry (plus its conf/model file) and no other code changes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from omegaconf import open_dict

from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import ConfigError
from gandi.core.rng import Streams
from gandi.learn.fitting import train_sampler
from gandi.learn.registry import MODELS, ModelSpec, model_spec
from gandi.learn.training_job import TrainedSampler
from gandi.plan.data import ActionScaler, LabelledActions
from gandi_tasks.toy_gmm import ToyGMM


def off_target_only(inputs):
    """A sampler trained on the off-target actions alone: what the search threw away."""
    return inputs.off


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setitem(MODELS, "gan_off_target", ModelSpec("gan_off_target", off_target_only, "tab:green"))
    return "gan_off_target"


def trained_on_the_toy(cfg, workdir):
    """(the sampler of ``cfg``'s model trained on the toy's experience, its on- and off-target actions)."""
    domain = ToyGMM.from_config(cfg.domain)
    on, off = domain.sample_experience(Streams(0).toy_experience())
    data = LabelledActions.without_context(on, off)
    scaler = ActionScaler(domain.action_low, domain.action_high)
    return train_sampler(RunSettings.from_config(cfg).learn, data, scaler, workdir, logger=None), on, off


def test_a_registered_model_trains_and_loads_without_other_changes(compose_cfg, tmp_path, registered):
    cfg = compose_cfg("domain=toy_gmm", "model=gan", "train.max_epochs=2", "train.histograms=false")
    with open_dict(cfg):
        cfg.model.name = registered
    validate(cfg)  # the config check reads the registry
    trained, on, off = trained_on_the_toy(cfg, tmp_path)
    assert trained.info["n_train"] == len(off)  # it trained on what its builder returned
    checkpoint = sorted((tmp_path / "checkpoints").glob("epoch_*.pt"))[-1]
    sampler = model_spec(registered).load_sampler(str(checkpoint), "cpu")
    samples = sampler.sample(np.zeros(0), 50, np.random.default_rng(0))
    assert samples.shape == (50, 2) and np.all(np.isfinite(samples))


@dataclass(frozen=True)
class NearestOnTarget:
    """A fit strategy with nothing to train: plans with the on-target actions themselves."""

    checkpoint: str = "on_target.npy"

    def check_networks(self, settings, action_dim, context_shape):
        pass

    def prepare(self, targets):
        actions = targets.request.scaler.from_unit(targets.rows[0].numpy())
        np.save(targets.request.checkpoint_dir / self.checkpoint, actions)
        return TrainedSampler(ChoiceSampler(actions), {"n_train": targets.inputs.info["n_train"]})


class ChoiceSampler:
    def __init__(self, actions):
        self.actions = actions

    def sample(self, context, k, rng):
        return self.actions[rng.integers(len(self.actions), size=k)]


def test_a_model_brings_its_own_fit_strategy(compose_cfg, tmp_path, monkeypatch):
    """fitting.py holds no model's branch: a registry entry with its own ``fit`` is prepared by it."""
    from gandi.learn.training_data import on_target

    monkeypatch.setitem(MODELS, "replay", ModelSpec("replay", on_target, "tab:grey", fit=NearestOnTarget()))
    cfg = compose_cfg("domain=toy_gmm", "model=gan")
    with open_dict(cfg):
        cfg.model.name = "replay"
    (tmp_path / "checkpoints").mkdir()
    trained, on, _ = trained_on_the_toy(cfg, tmp_path)
    assert trained.info == {"n_train": len(on)}
    np.testing.assert_allclose(np.load(tmp_path / "checkpoints" / "on_target.npy"), on, atol=1e-5)
    assert model_spec("replay").checkpoint == "on_target.npy" and not model_spec("replay").selects_epoch
    drawn = trained.sampler.sample(np.zeros(0), 5, np.random.default_rng(0))
    assert all(any(np.allclose(d, a, atol=1e-5) for a in on) for d in drawn)


def test_an_unknown_model_is_refused_naming_the_key(compose_cfg):
    cfg = compose_cfg("domain=toy_gmm")
    with open_dict(cfg):
        cfg.model.name = "not_a_model"
    with pytest.raises(
        ConfigError, match=r"model\.name: must be one of \['uniform', 'gan', .*'gandi'.*\] \(got 'not_a_model'\)"
    ):
        validate(cfg)


def test_the_torch_free_table_names_every_entry_with_its_flags():
    """gandi.learn.models is what the config check reads; the registry builds its entries from it."""
    from gandi.learn import models

    assert list(MODELS) == list(models.MODELS)
    assert all(MODELS[name].about == models.MODELS[name] for name in MODELS)


def test_a_model_registered_at_run_time_is_in_the_torch_free_table_until_removed(monkeypatch):
    from gandi.learn.models import MODELS as ABOUT
    from gandi.learn.models import model_of

    with monkeypatch.context() as patched:
        patched.setitem(MODELS, "gan_off_target", ModelSpec("gan_off_target", off_target_only, "tab:green"))
        assert model_of("gan_off_target").colour == "tab:green" and model_of("gan_off_target").trained
    assert "gan_off_target" not in ABOUT and "gan_off_target" not in MODELS


def test_a_family_the_model_lacks_is_refused_as_its_options_are_read(compose_cfg):
    cfg = compose_cfg("domain=toy_gmm", "model=gan_weighted", "model.family=flow")
    with pytest.raises(ConfigError, match=r"^model\.family: model=gan_weighted has the families \['gan'\]"):
        RunSettings.from_config(cfg)


def test_untrained_models_are_the_episode_free_ones_of_the_report():
    from gandi.report.sweep_results import EPISODE_FREE_MODELS

    assert EPISODE_FREE_MODELS == {name for name, spec in MODELS.items() if not spec.trained} == {"uniform"}


def test_a_registered_architecture_builds_nets_that_train(monkeypatch):
    import torch
    from torch import nn

    from gandi.learn.nets import CONTEXT_ENCODERS, ConditionalNet
    from gandi.learn.options import CONTEXT_KINDS, ArchSettings

    class MeanOfRows(nn.Module):
        """Encodes an (objects x pose) context by the mean pose: order-free, two features."""

        def __init__(self, context_shape):
            super().__init__()
            self.out_dim = context_shape[-1]

        def forward(self, c):
            return c.mean(dim=1)

    monkeypatch.setitem(CONTEXT_ENCODERS, "mean_rows", lambda spec: MeanOfRows(spec.context_shape))
    assert "mean_rows" in CONTEXT_KINDS  # what the config check reads, torch-free
    arch = ArchSettings("mean_rows", noise_dim=4, d_hidden=(16,), g_hidden=(16,), w_hidden=(16,))
    net = ConditionalNet(arch.discriminator(2, (5, 2)))
    c = torch.randn(8, 5, 2)
    out = net(torch.randn(8, 2), c)
    assert out.shape == (8, 1)
    # the registered encoder is the one used: permuting a context's objects leaves the output as it was
    x = torch.randn(8, 2)
    assert torch.allclose(net(x, c), net(x, c[:, torch.randperm(5)]), atol=1e-6)
    out.sum().backward()
    assert all(p.grad is not None for p in net.parameters())
