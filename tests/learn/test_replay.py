"""``model.family=replay``: the target set drawn at a context's nearest rows with jitter, as a
sampler, from its checkpoint, and as a run of ``gan`` and ``gandi``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gandi.core.errors import ConfigError
from gandi.learn.generators.replay import REPLAY_FILE, ReplaySampler
from gandi.learn.options import FamilySettings
from gandi.learn.registry import model_spec
from gandi.plan.data import ActionScaler, ContextScaler

BOX = ActionScaler(np.array([0.0, -1.0]), np.array([2.0, 1.0]))
BOX_1D = ActionScaler(np.array([-1.0]), np.array([1.0]))


def _two_clusters(jitter: float = 0.0, neighbours: int = 3) -> ReplaySampler:
    """Rows at context 0 hold actions near (-0.5, -0.5), at context 1 near (0.5, 0.5), unit space."""
    actions = np.array([[-0.5, -0.5], [-0.4, -0.5], [-0.5, -0.4], [0.5, 0.5], [0.4, 0.5], [0.5, 0.4]])
    contexts = np.array([[0.0], [0.0], [0.0], [1.0], [1.0], [1.0]])
    return ReplaySampler(actions, contexts, BOX, None, jitter, neighbours)


def test_a_context_draws_the_target_actions_of_its_nearest_rows():
    sampler = _two_clusters()
    near_one = BOX.to_unit(sampler.sample(np.array([0.9]), 200, np.random.default_rng(0)))
    assert np.all(near_one >= 0.4 - 1e-12)  # only context 1's rows, no jitter
    assert {tuple(np.round(a, 6)) for a in near_one} == {(0.5, 0.5), (0.4, 0.5), (0.5, 0.4)}
    near_zero = BOX.to_unit(sampler.sample(np.array([0.2]), 50, np.random.default_rng(0)))
    assert np.all(near_zero <= -0.4 + 1e-12)


def test_rows_tied_with_the_last_neighbour_are_all_drawn():
    sampler = _two_clusters(neighbours=1)  # the nearest row is tied with its context's two others
    drawn = BOX.to_unit(sampler.sample(np.array([1.0]), 300, np.random.default_rng(1)))
    assert len({tuple(np.round(a, 6)) for a in drawn}) == 3
    no_context = ReplaySampler(np.linspace(-1, 1, 40)[:, None], np.zeros((40, 0)), BOX_1D, None, 0.0, 5)
    assert len(np.unique(no_context.sample(np.zeros(0), 2000, np.random.default_rng(2)))) == 40


def test_jitter_spreads_the_draws_inside_the_box_reproducibly():
    sampler = _two_clusters(jitter=0.1)
    first = sampler.sample(np.array([1.0]), 4000, np.random.default_rng(3))
    again = sampler.sample(np.array([1.0]), 4000, np.random.default_rng(3))
    np.testing.assert_array_equal(first, again)
    unit = BOX.to_unit(first)
    assert np.all(np.abs(unit) <= 1.0)
    assert 0.09 < np.std(unit[:, 0]) < 0.125  # sqrt(0.1^2 + the rows' own variance 0.0022) = 0.11
    assert abs(unit.mean(axis=0) - np.array([0.4667, 0.4667])).max() < 0.02


def test_contexts_are_standardised_before_the_neighbours_are_found(tmp_path):
    scaler = ContextScaler(np.array([10.0]), np.array([2.0]))  # raw 10 -> 0, raw 12 -> 1
    sampler = ReplaySampler(_two_clusters().actions, _two_clusters().contexts, BOX, scaler, 0.0, 3)
    assert np.all(BOX.to_unit(sampler.sample(np.array([11.8]), 20, np.random.default_rng(0))) >= 0.4 - 1e-12)
    path = sampler.save(tmp_path / REPLAY_FILE, {"model": "gan", "family": "replay", **_meta(scaler)})
    loaded = ReplaySampler.from_checkpoint(path)
    rng_a, rng_b = np.random.default_rng(4), np.random.default_rng(4)
    contexts = np.array([[11.8], [9.0], [10.9]])
    np.testing.assert_array_equal(loaded.sample_batch(contexts, rng_a), sampler.sample_batch(contexts, rng_b))
    assert loaded.source == path and loaded.context_shape == (1,)


def _meta(scaler: ContextScaler) -> dict:
    from gandi.plan.data import scalers_to_meta

    return scalers_to_meta(BOX, scaler)


def test_the_family_picks_the_fit_and_a_model_without_families_refuses_one():
    replay = model_spec("gandi", FamilySettings(family="replay"))
    assert replay.checkpoint == REPLAY_FILE and not replay.selects_epoch
    assert model_spec("gandi", FamilySettings()).selects_epoch and model_spec("gandi").selects_epoch
    assert model_spec("gan", FamilySettings(family="replay")).targets is model_spec("gan").targets
    with pytest.raises(ConfigError, match=r"model.family: model=gan_weighted has the families \['gan'\]"):
        model_spec("gan_weighted", FamilySettings(family="replay"))
    with pytest.raises(ConfigError, match="model.family: must be one of"):
        FamilySettings(family="diffusion")


@pytest.mark.parametrize("model", ["gan", "gandi"])
def test_replay_runs_for_gan_and_gandi_and_plans_with_its_targets(compose_cfg, tmp_path, model):
    from gandi.learn.generators.replay import REPLAY_FORMAT
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing",
        f"model={model}",
        "model.family=replay",
        "train.episodes=2",
        "eval.repetitions=4",
        "planner.budget.max_samples=300",
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    r = run(cfg, tmp_path / "run")
    assert r["family"] == "replay" and r["training"]["epochs"] == 0 and "chosen_epoch" not in r
    assert r["training"]["replay_rows"] == r["training"]["n_train"] > 0
    assert 0.0 <= r["success_rate"] <= 1.0 and r["interleaved"]
    assert not list((tmp_path / "run" / "checkpoints").glob("epoch_*.pt"))
    import torch

    saved = torch.load(tmp_path / "run" / "checkpoints" / REPLAY_FILE, weights_only=True)
    assert saved["format"] == REPLAY_FORMAT and saved["meta"]["family"] == "replay"
    assert json.loads((tmp_path / "run" / "results.json").read_text())["family"] == "replay"
