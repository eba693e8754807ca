"""Checkpoint selection, seed ranges, and parallel evaluation equal to serial."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from gandi.config.groups import EvalSettings
from gandi.config.seed_ranges import check_seed_ranges
from gandi.config.settings import RunSettings
from gandi.core.errors import ConfigError
from gandi.evaluate.trials import (
    UNIFORM,
    TrialRunner,
    TrialSetup,
    select_epoch,
    selection_epochs,
    summarize,
)
from gandi.learn.generators.gan import GANModule
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.training.callbacks import epoch_checkpoint_name
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, save_checkpoint
from gandi.run.planning import evaluation_settings


def test_selection_picks_the_argmax_of_fabricated_scores():
    assert select_epoch({10: 3, 20: 7, 30: 5, 40: 6}) == 20
    assert select_epoch({1: 0}) == 1
    with pytest.raises(ValueError):
        select_epoch({})


def test_selection_ties_go_to_the_earliest_epoch():
    assert select_epoch({30: 6, 10: 6, 20: 2, 40: 6}) == 10


def test_selection_epochs_follow_the_stride_and_keep_the_last():
    assert selection_epochs(range(1, 26), 10) == [10, 20, 25]
    assert selection_epochs(range(1, 21), 10) == [10, 20]
    assert selection_epochs(range(1, 6), None) == [5]
    assert selection_epochs([], 10) == []


def test_training_selection_and_evaluation_seeds_must_be_disjoint(compose_cfg):
    check_seed_ranges(0, EvalSettings(), training_end=500)
    with pytest.raises(ConfigError, match=r"^eval.select_seed_start: its instance seeds overlap collect.seed_start"):
        check_seed_ranges(0, EvalSettings(select_seed_start=100), training_end=500)
    with pytest.raises(ConfigError, match=r"^eval.seed_start: its instance seeds overlap eval.select_seed_start"):
        check_seed_ranges(0, EvalSettings(seed_start=2000005), training_end=500)


@pytest.fixture(scope="module")
def generator_checkpoint(tmp_path_factory):
    """An untrained (seeded) generator for bin packing, saved as the Trainer would save it."""
    torch.manual_seed(0)
    arch = ArchSettings("dense", noise_dim=4, d_hidden=(32,), g_hidden=(32, 32), w_hidden=(32,))
    module = GANModule(
        arch.discriminator(2, (2,)), arch.generator(2, (2,)), OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None)
    )
    path = tmp_path_factory.mktemp("ckpt") / epoch_checkpoint_name(1)
    meta = {
        "action_low": [-0.5, 0.0],
        "action_high": [0.5, 0.3],
        "context_mean": [6.5, 0.08],
        "context_std": [1.1, 0.02],
    }
    save_checkpoint(path, {"epoch": 1, "global_step": 1, "meta": meta, **module.export_weights()}, GENERATOR_FORMAT)
    return str(path)


@pytest.fixture(scope="module")
def runners():
    """A serial and a 2-process runner of the same bin-packing setup (run seed 3, a count budget
    of 60 samples), shared by the tests below: the pool's processes start once."""
    from conftest import CONF
    from hydra import compose, initialize_config_dir

    from gandi.config.schema import register_schema

    register_schema()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["domain=bin_packing", "planner.budget.max_samples=60"])
    setup = TrialSetup(
        OmegaConf.to_container(cfg.domain, resolve=True), RunSettings.from_config(cfg).planner, run_seed=3
    )
    serial, parallel = TrialRunner(setup, workers=1), TrialRunner(setup, workers=2)
    try:
        yield setup, serial, parallel
    finally:
        serial.close()
        parallel.close()


def test_parallel_and_serial_evaluation_agree(runners, generator_checkpoint):
    _, serial, parallel = runners
    seeds = list(range(1_000_000, 1_000_008))
    for spec in (UNIFORM, generator_checkpoint):
        a, b = serial.run(spec, seeds), parallel.run(spec, seeds)
        strip = lambda ts: [(t.seed, t.success, t.expansions, t.sampled_actions) for t in ts]  # noqa: E731
        assert strip(a) == strip(b)
    # and order does not matter: the same trials in reverse give the same outcomes
    assert strip(serial.run(UNIFORM, seeds[::-1]))[::-1] == strip(serial.run(UNIFORM, seeds))
    outcomes = [t.success for t in a]
    assert summarize(a)["success_rate"] == np.mean(outcomes)


def test_interleaved_pairs_are_the_searches_each_sampler_makes_alone(runners, generator_checkpoint):
    """Under a count budget a pair's two searches, run back to back in either order, are the
    searches each sampler makes alone; which goes first alternates from pair to pair."""
    setup, serial, parallel = runners
    seeds = list(range(1_000_000, 1_000_004))
    strip = lambda ts: [(t.seed, t.repeat, t.success, t.expansions, t.sampled_actions, t.checks) for t in ts]  # noqa: E731
    learned, uniform = serial.run_pairs(generator_checkpoint, seeds, repeats=2)
    assert strip(learned) == strip(serial.run(generator_checkpoint, seeds, repeats=2))
    assert strip(uniform) == strip(serial.run(UNIFORM, seeds, repeats=2))
    assert [t.order for t in learned] == [0, 1] * 4 and [t.order for t in uniform] == [1, 0] * 4
    assert all(t.order is None for t in serial.run(UNIFORM, seeds[:1]))
    learned_parallel, uniform_parallel = parallel.run_pairs(generator_checkpoint, seeds, repeats=2)
    assert strip(learned_parallel) == strip(learned) and strip(uniform_parallel) == strip(uniform)
    assert parallel.pool is not None and parallel.pool.submit(torch.get_num_threads).result() == setup.threads == 1
    assert all(t.cpu_seconds > 0 and t.stop for t in learned + uniform)


def test_a_time_limit_replaces_the_count_budget(compose_cfg):
    run = RunSettings.from_config(compose_cfg("domain=bin_packing", "eval.time_limit=5"))
    planner = evaluation_settings(run)
    assert (planner.budget.seconds, planner.budget.max_samples, planner.budget.clock) == (5.0, None, "cpu")
    wall = RunSettings.from_config(compose_cfg("domain=bin_packing", "eval.time_limit=5", "planner.budget.clock=wall"))
    assert evaluation_settings(wall).budget.clock == "wall"
    assert run.planner.budget.max_samples == 2000  # collection keeps the count budget
    counted = RunSettings.from_config(compose_cfg("domain=bin_packing"))
    assert evaluation_settings(counted) == counted.planner == run.planner


def test_coverage_reports_the_feasible_share_by_depth_and_the_failed_budget():
    from helpers.line_domain import LineDomain

    from gandi.evaluate.trials import Trial, coverage
    from gandi.plan.data import ActionScaler
    from gandi.plan.samplers import UniformSampler
    from gandi.plan.search import Budget, search

    domain = LineDomain(min_step=0.6)  # a uniform step in [-1, 1] is feasible with probability 0.2
    uniform = UniformSampler(ActionScaler(domain.action_low, domain.action_high))
    trials = [
        Trial.from_search(
            s, search(domain, domain.instance(s), uniform, np.random.default_rng(s), budget=Budget(max_samples=15))
        )
        for s in range(200)
    ]
    out = coverage(trials)
    assert abs(out["feasible_share"] - 0.2) < 0.03
    assert abs(out["feasible_share_by_depth"][0] - 0.2) < 0.03
    assert not all(t.success for t in trials) and any(t.success for t in trials)
    # failed searches spent about 4/5 of their budget on infeasible steps (a little less: they walked)
    assert 0.7 < out["failed_budget_infeasible"] < 0.9
    assert summarize(trials)["feasible_share"] == out["feasible_share"]
