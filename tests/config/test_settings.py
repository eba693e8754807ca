"""The composed config maps onto the run's settings once (``RunSettings.from_config``)."""

from __future__ import annotations

import pytest

from gandi.config.settings import RunSettings
from gandi.core.errors import ConfigError
from gandi.learn.options import CVAESettings


def test_the_composed_config_becomes_settings(compose_cfg):
    run = RunSettings.from_config(compose_cfg("domain=bin_packing", "optim=paper", "seed=3", "eval.repetitions=7"))
    assert (run.seed, run.learn.train.seed, run.model, run.episodes) == (3, 3, "gandi", 20)
    assert run.learn.arch.d_activation == "relu" and run.learn.optim.d_lr == 1e-3
    assert run.eval.eval_seeds() == list(range(1_000_000, 1_000_007))
    assert run.planner.budget.max_samples == 2000 and run.planner.reconsider_penalty == 0.5
    assert run.learn.train.checkpoint_every == run.eval.select_every == 10


def test_an_unknown_key_of_a_group_is_named(compose_cfg):
    with pytest.raises(ConfigError, match=r"eval\.repetitionz: not a key of eval"):
        RunSettings.from_config(compose_cfg("domain=bin_packing", "+eval.repetitionz=3"))


def test_a_models_own_keys_reach_its_module(compose_cfg):
    from gandi.learn.generators.cvae import cvae_module

    learn = RunSettings.from_config(compose_cfg("domain=bin_packing", "model=cvae", "model.decoder_std=0.2")).learn
    assert learn.options == CVAESettings(beta=1.0, decoder_std=0.2)  # parsed once, typed
    assert cvae_module(learn, 2, (2,)).options.decoder_std == 0.2
    with pytest.raises(ConfigError, match=r"model\.betta: not a key of model=cvae"):
        RunSettings.from_config(compose_cfg("domain=bin_packing", "model=cvae", "+model.betta=2"))
