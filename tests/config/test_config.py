"""Config composition and bad input: clear errors that name the key, nothing half-written."""

from __future__ import annotations

import itertools

import pytest
from hydra.errors import MissingConfigException

from gandi.config.settings import learn_settings
from gandi.core.errors import ConfigError
from gandi.learn.nets import ConditionalNet
from gandi.learn.registry import MODELS as REGISTRY
from gandi.run.job import run

MODELS = tuple(REGISTRY)  # every registered model has its conf/model file
ARCHS = ("dense", "conv")
OPTIMS = ("stable", "paper")


@pytest.mark.parametrize("model, arch, optim", list(itertools.product(MODELS, ARCHS, OPTIMS)))
def test_every_model_arch_and_optimiser_preset_composes(compose_cfg, model, arch, optim):
    cfg = compose_cfg(f"model={model}", f"arch={arch}", f"optim={optim}")
    assert (cfg.model.name, cfg.arch.kind, cfg.optim.name) == (model, arch, optim)
    # the composed values build real nets (the conv stack on a matrix context, as stow will use)
    learn = learn_settings(cfg)
    a, o = learn.arch, learn.optim
    context = (10, 2) if arch == "conv" else (0,)
    for spec in (a.discriminator(2, context), a.generator(2, context), a.ratio(2, context)):
        ConditionalNet(spec)
    assert o.ema_decay is None if optim == "paper" else 0 < o.ema_decay < 1
    if model in ("gandi", "gan_weighted"):
        assert learn.importance.lr == 1.0
    # the optimiser preset picks the discriminator's activation, which lives in arch
    assert a.d_activation == ("relu" if optim == "paper" else "leaky_relu")


def test_paper_presets_match_the_appendix(compose_cfg):
    cfg = compose_cfg("optim=paper", "train=paper", "arch=conv")
    assert (cfg.optim.d_lr, cfg.optim.g_lr, cfg.train.batch_size, cfg.train.max_epochs) == (1e-3, 1e-3, 32, 500)
    assert list(cfg.arch.d_hidden) == [32, 256, 32] and list(cfg.arch.g_hidden) == [32, 32, 32]


def test_unknown_group_option_names_the_group(compose_cfg):
    with pytest.raises(MissingConfigException, match=r"model.*nosuchmodel"):
        compose_cfg("model=nosuchmodel")


@pytest.mark.parametrize(
    "domain, override, key",
    [
        ("toy_gmm", "domain.n_p=-5", "domain.n_p"),
        ("toy_gmm", "domain.n_q=0", "domain.n_q"),
        ("toy_gmm", "train.episodes=-3", "train.episodes"),
        ("toy_gmm", "train.max_epochs=0", "train.max_epochs"),
        ("toy_gmm", "train.batch_size=0", "train.batch_size"),
        ("toy_gmm", "seed=-1", "seed"),
        ("toy_gmm", "domain.p.stds=[0.2]", "domain.p.stds"),
        ("toy_gmm", "domain.context_shape=[3]", "domain.context_shape"),
        ("bin_packing", "train.episodes=0", "train.episodes"),
        ("bin_packing", "eval.time_limit=-5", "eval.time_limit"),
        ("bin_packing", "eval.workers=0", "eval.workers"),
        ("bin_packing", "eval.select_every=0", "eval.select_every"),
        ("bin_packing", "planner.k=0", "planner.k"),
        ("bin_packing", "planner.policy=best_first", "planner.policy"),
        ("bin_packing", "planner.budget.clock=sun", "planner.budget.clock"),
        ("bin_packing", "eval.select_by=luck", "eval.select_by"),
        ("bin_packing", "stage=evaluate", "stage"),
        ("bin_packing", "planner.budget.max_samples=-5", "planner.budget.max_samples"),
        ("bin_packing", "domain.size_max=[0.1]", "domain.size_max"),
        ("bin_packing", "domain.width=0", "domain.width"),
        ("stow", "domain.n_obstacles=-1", "domain.n_obstacles"),
        ("reconfiguration", "domain.min_blockers=6", "domain.min_blockers"),
        ("corridor", "domain.trap_below=1.0", "domain.trap_below"),
        ("bin_packing", "domain.context_shape=[3]", "domain.context_shape"),
        ("bin_packing", "eval.sampler_buffer=0", "eval.sampler_buffer"),
        ("bin_packing", "arch.init=he", "arch.init"),
        ("bin_packing", "arch.kind=mlp", "arch.kind"),
        ("bin_packing", "arch.d_activation=swish", "arch.d_activation"),
        ("toy_gmm", "arch.activation=swish", "arch.activation"),
        ("bin_packing", "eval.sampler_lookahead=-1", "eval.sampler_lookahead"),
        ("bin_packing", "train.checkpoint_every=0", "train.checkpoint_every"),
        ("bin_packing", "train.checkpoint_every=3", "multiple of train.checkpoint_every"),  # select_every is 10
    ],
)
def test_bad_values_name_the_key_and_write_nothing(compose_cfg, tmp_path, domain, override, key):
    cfg = compose_cfg(f"domain={domain}", override)
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        run(cfg, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_finished_run_is_not_overwritten(compose_cfg, tmp_path):
    (tmp_path / "results.json").write_text('{"mine": 1}')
    with pytest.raises(ConfigError, match=r"results.json exists.*overwrite=true"):
        run(compose_cfg("model=uniform"), tmp_path)
    assert (tmp_path / "results.json").read_text() == '{"mine": 1}'


@pytest.mark.parametrize(
    "experiment, domain, arch",
    [
        ("paper_bin_packing", "bin_packing", "dense"),
        ("paper_bin_packing_equal_steps", "bin_packing", "dense"),
        ("paper_stow", "stow", "conv"),
        ("paper_reconfiguration", "reconfiguration", "conv"),
    ],
)
def test_experiment_presets_compose(compose_cfg, experiment, domain, arch):
    cfg = compose_cfg(f"experiment={experiment}")
    assert (cfg.model.family, cfg.eval.select_by) == ("gan", "trials")  # the paper's GANDI, its selection
    assert cfg.train.checkpoint_every == cfg.eval.select_every  # checkpoints exactly where selection looks
    assert (cfg.domain.name, cfg.arch.kind, cfg.train.max_epochs) == (
        domain,
        arch,
        500 if "equal" not in experiment else None,
    )
    spec = learn_settings(cfg).arch.generator(2, tuple(cfg.domain.context_shape))
    ConditionalNet(spec)


@pytest.mark.parametrize(
    "overrides, family, select_by",
    [
        ((), "flow", "nll"),  # the main command: bin packing's GANDI trains the flow (docs/final.md, round 2)
        (("model.family=gan",), "gan", "trials"),
        (("model.family=flow", "eval.select_by=trials"), "flow", "trials"),
        (("domain=stow",), "gan", "trials"),
        (("domain=reconfiguration",), "gan", "trials"),
        (("domain=toy_gmm",), "gan", "trials"),
        (("model=gan",), "gan", "trials"),
        (("model=gan", "model.family=flow"), "flow", "nll"),
    ],
)
def test_gandis_family_is_its_domains_and_a_flow_is_chosen_by_likelihood(compose_cfg, overrides, family, select_by):
    cfg = compose_cfg(*overrides)
    assert (cfg.model.family, cfg.eval.select_by) == (family, select_by)
