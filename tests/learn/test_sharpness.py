"""sir's sharpness at a node and the temperature fitted to a target (gandi.learn.ratio.sharpness)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gandi.core.errors import CheckpointError, ConfigError
from gandi.learn.options import ArchSettings, SIRSettings
from gandi.learn.ratio.importance import RatioModule
from gandi.learn.ratio.resampling import RatioScorer
from gandi.learn.ratio.sharpness import (
    TEMPERATURES,
    calibrated_temperature,
    candidate_weights,
    ess_share,
    unit_box_draws,
)
from gandi.plan.data import ActionScaler, ContextScaler


def test_the_share_is_one_for_a_flat_ratio_and_one_in_n_for_a_single_candidate():
    assert ess_share(np.ones((3, 8))) == pytest.approx(1.0)
    one_hot = np.zeros((2, 8))
    one_hot[:, 3] = 5.0
    assert ess_share(one_hot) == pytest.approx(1 / 8)
    assert ess_share(np.zeros((4, 8))) == 1.0  # no positive weight: sir draws uniformly there
    w = np.random.default_rng(0).exponential(size=(50, 24))
    assert ess_share(w, 0.5) < ess_share(w) < ess_share(w, 2.0)  # sharper below 1, flatter above


@pytest.mark.parametrize("target", [0.3, 0.6, 0.9])
def test_the_calibrated_temperature_meets_its_target(target):
    w = np.random.default_rng(1).lognormal(sigma=1.0, size=(64, 24))
    t = calibrated_temperature(w, target)
    assert TEMPERATURES[0] < t < TEMPERATURES[1] and ess_share(w, t) == pytest.approx(target, abs=1e-3)


def test_out_of_range_targets_take_the_nearest_end():
    w = np.random.default_rng(2).lognormal(sigma=0.1, size=(16, 24))  # nearly flat
    assert calibrated_temperature(w, 0.01) == TEMPERATURES[0]
    assert calibrated_temperature(np.ones((4, 24)), 0.5) == TEMPERATURES[0]  # flat at any temperature
    assert calibrated_temperature(w, 1.0) == TEMPERATURES[1]


def test_the_candidates_are_scored_at_distinct_training_contexts():
    spec = ArchSettings("dense", 4, (8,), (8,), (16,)).ratio(2, (3,))
    torch.manual_seed(0)
    ratio = RatioModule(spec)
    contexts = torch.tensor([[0.0, 1.0, 2.0]] * 5 + [[1.0, 0.0, 0.0]] * 3)
    w = candidate_weights(ratio, contexts, 24, np.random.default_rng(0))
    assert w.shape == (2, 24) and (w >= 0).all()


def test_a_target_needs_a_checkpoint_fit_with_one():
    spec = ArchSettings("dense", 4, (8,), (8,), (16,)).ratio(1, (1,))
    scaler = ActionScaler(np.zeros(1), np.ones(1))
    contexts = ContextScaler.fit(np.zeros((2, 1)))
    plain = RatioScorer(RatioModule(spec), scaler, contexts)
    assert plain.settings_for(SIRSettings()).temperature == 1.0
    with pytest.raises(CheckpointError, match="model.target_ess"):
        plain.settings_for(SIRSettings(target_ess=0.8))
    fitted = RatioScorer(RatioModule(spec), scaler, contexts, temperature=0.4)
    assert fitted.settings_for(SIRSettings(target_ess=0.8)).temperature == 0.4
    assert fitted.settings_for(SIRSettings()).temperature == 1.0  # the target unset: model.temperature
    with pytest.raises(ConfigError, match="model.target_ess"):
        SIRSettings(target_ess=0.0)


def test_the_candidates_are_the_planners_uniform_draws_as_the_ratio_sees_them():
    """sir's candidates are the uniform sampler's, scored in the nets' scaled space: the
    calibration's draws must have their distribution there, [-1, 1] per column."""
    from gandi.plan.samplers import UniformSampler

    scaler = ActionScaler(np.array([0.2, -3.0]), np.array([0.5, 1.0]))
    planner = scaler.to_unit(UniformSampler(scaler).sample(np.zeros(0), 4000, np.random.default_rng(0)))
    draws = unit_box_draws(4000, 2, np.random.default_rng(1))
    for column in range(2):
        a, b = np.sort(planner[:, column]), np.sort(draws[:, column])
        assert np.max(np.abs(a - b)) < 0.1  # the same quantiles: the same uniform distribution
