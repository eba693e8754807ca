"""Domains whose action starts with a discrete choice: every sampler draws it uniformly."""

from __future__ import annotations

import numpy as np

from gandi.plan.data import ActionScaler
from gandi.plan.samplers import UniformChoice, UniformSampler, learned_actions, planning_sampler
from gandi_tasks.base import DomainBase

PLACEMENT = UniformSampler(ActionScaler(np.array([0.0, 0.0]), np.array([0.7, 0.4])))


class WithChoices(DomainBase):
    n_choices = 5


def test_the_choice_is_uniform_and_the_rest_comes_from_the_inner_sampler():
    actions = UniformChoice(PLACEMENT, 5).sample(np.zeros((6, 2)), 5000, np.random.default_rng(0))
    assert actions.shape == (5000, 3)
    counts = np.bincount(actions[:, 0].astype(int), minlength=5)
    assert set(np.unique(actions[:, 0])) == {0.0, 1.0, 2.0, 3.0, 4.0}
    assert np.all(np.abs(counts / 5000 - 0.2) < 0.03)
    assert np.all((actions[:, 1:] >= 0) & (actions[:, 1:] <= [0.7, 0.4]))


def test_the_same_rng_gives_the_same_actions():
    a = UniformChoice(PLACEMENT, 5).sample(np.zeros((6, 2)), 10, np.random.default_rng(1))
    b = UniformChoice(PLACEMENT, 5).sample(np.zeros((6, 2)), 10, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)


def test_only_domains_with_choices_are_wrapped_and_stripped():
    assert planning_sampler(DomainBase(), PLACEMENT) is PLACEMENT
    assert isinstance(planning_sampler(WithChoices(), PLACEMENT), UniformChoice)
    actions = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(learned_actions(WithChoices(), actions), actions[:, 1:])
    assert learned_actions(DomainBase(), actions) is actions
