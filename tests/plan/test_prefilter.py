"""``model.prefilter``: actions the domain's cheap checks refuse are redrawn before the arm check,
at most ``model.prefilter_draws`` per returned action, in selection and evaluation only."""

from __future__ import annotations

import numpy as np
import pytest

from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import ConfigError
from gandi.plan.domains import make_planning_domain
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import prefiltered
from gandi.run.planning import evaluation_settings, experience_cache


def test_refused_slots_are_drawn_again_until_they_pass_or_the_draws_run_out():
    pool = iter([[5.0], [1.0], [7.0], [9.0], [8.0]])  # what each redraw gives, one slot at a time
    actions, redrawn = prefiltered(
        np.array([[2.0], [6.0]]),
        lambda n: np.array([next(pool) for _ in range(n)]),
        lambda a: a[:, 0] > 4.0,  # refused: above 4
        draws=3,
    )
    # slot 0 passed at once; slot 1 drew 5 (refused), then 1 (passes)
    assert actions.tolist() == [[2.0], [1.0]] and redrawn == 2
    stubborn, redrawn = prefiltered(np.array([[6.0]]), lambda n: np.full((n, 1), 9.0), lambda a: a[:, 0] > 4, 4)
    assert stubborn.tolist() == [[9.0]] and redrawn == 3  # kept after its 4 draws; the domain refuses it


def test_a_prefiltered_search_charges_only_the_actions_it_returns(compose_cfg):
    run = RunSettings.from_config(compose_cfg("domain=bin_packing", "model=uniform", "model.prefilter=true"))
    planner = evaluation_settings(run)
    assert planner.prefilter_draws == 8 and run.planned.prefilter_draws is None  # collection keeps the paper's
    domain = make_planning_domain(run.domain)
    spent = {"plain": 0, "filtered": 0}
    for seed in (5_000_000, 5_000_001, 5_000_002, 5_000_003):
        instance = domain.instance(seed)
        plain = run.planned.plan(domain, instance, domain_uniform_sampler(domain), np.random.default_rng(seed))
        filtered = planner.plan(domain, instance, domain_uniform_sampler(domain), np.random.default_rng(seed))
        assert plain.stats.prefiltered == 0 and filtered.stats.prefiltered > filtered.stats.sampled_actions
        assert filtered.stats.sampled_actions <= planner.budget.max_samples + planner.k
        spent["plain"] += plain.stats.sampled_actions
        spent["filtered"] += filtered.stats.sampled_actions
    # redrawn candidates are not sampled actions: at equal samples the prefilter is free (about 3,400 against 700)
    assert spent["filtered"] < 0.5 * spent["plain"]


def test_the_prefilter_leaves_the_experience_cache_and_is_refused_when_not_a_flag(compose_cfg):
    plain = RunSettings.from_config(compose_cfg("domain=bin_packing", "model=gan"))
    filtered = RunSettings.from_config(compose_cfg("domain=bin_packing", "model=gan", "model.prefilter=true"))
    domain = make_planning_domain(plain.domain)
    assert experience_cache(plain, domain).key == experience_cache(filtered, domain).key
    assert filtered.learn.options == plain.learn.options  # not a key of the sampler's own
    with pytest.raises(ConfigError, match="model.prefilter_draws"):
        validate(compose_cfg("model=uniform", "model.prefilter=true", "model.prefilter_draws=1"))
