"""Stow's base relative to its placement (``domain.base_frame=relative``): actions (x, y, distance,
bearing) that the domain maps to the paper's absolute base before its real checks."""

from __future__ import annotations

import numpy as np
import pytest

from gandi_tasks.stow import (
    RELATIVE_HIGH,
    RELATIVE_LOW,
    PaperUniformInRelativeFrame,
    RelativeUniformStowSampler,
    Stow,
    absolute_bases,
    relative_bases,
)


def test_the_two_frames_map_onto_each_other():
    rng = np.random.default_rng(0)
    relative = np.concatenate([rng.uniform(-0.7, 0.7, (200, 1)), rng.uniform(0, 0.3, (200, 1))], axis=1)
    relative = np.concatenate([relative, rng.uniform(RELATIVE_LOW, RELATIVE_HIGH, (200, 2))], axis=1)
    np.testing.assert_allclose(relative_bases(absolute_bases(relative)), relative, atol=1e-12)
    bases = absolute_bases(relative)[:, 2:]
    assert np.all(bases[:, 1] <= relative[:, 1] + 1e-12)  # a bearing in [-pi, 0]: the base stands in front
    np.testing.assert_allclose(np.hypot(*(bases - relative[:, :2]).T), relative[:, 2], atol=1e-12)


def test_a_relative_action_is_checked_as_its_absolute_one():
    absolute, relative = Stow(), Stow(base_frame="relative")
    assert relative.action_low.tolist()[2:] == RELATIVE_LOW.tolist() and absolute.action_low[2] == -2.0
    instance = absolute.instance(9_100_000)
    state = absolute.initial_state(instance)
    context = absolute.context(instance, state)
    # the paper's sampler finds bases that reach, so the batch holds feasible and infeasible actions
    actions = absolute.uniform_sampler().sample(context, 12, np.random.default_rng(1))
    expected = absolute.step_many(instance, state, actions)
    got = relative.step_many(instance, state, relative_bases(actions))
    assert [t.reason for t in got] == [t.reason for t in expected]
    assert [t.state for t in got] == [t.state for t in expected] and any(t.feasible for t in got)
    refused = relative.cheap_refusals(instance, state, relative_bases(actions))
    assert refused.tolist() == absolute.cheap_refusals(instance, state, actions).tolist()


def test_the_relative_uniform_sampler_draws_in_its_box_and_the_frame_refuses_a_base_search():
    domain = Stow(base_frame="relative")
    sampler = domain.uniform_sampler()
    assert isinstance(sampler, RelativeUniformStowSampler)
    actions = sampler.sample(np.zeros((10, 2)), 500, np.random.default_rng(2))
    assert np.all(actions >= domain.action_low - 1e-12) and np.all(actions <= domain.action_high + 1e-12)
    with pytest.raises(ValueError, match="^base_proposal: orders the paper's base search"):
        Stow(base_frame="relative", base_proposal="learned")
    with pytest.raises(ValueError, match="^base_frame: must be one of"):
        Stow(base_frame="polar")


def test_the_paper_uniform_in_the_relative_frame_draws_the_papers_actions():
    paper, relative = Stow(), Stow(base_frame="relative", relative_uniform="paper")
    sampler = relative.uniform_sampler()
    assert isinstance(sampler, PaperUniformInRelativeFrame)
    instance = paper.instance(9_100_001)
    context = paper.context(instance, paper.initial_state(instance))
    expected = paper.uniform_sampler().sample(context, 8, np.random.default_rng(3))
    got = sampler.sample(context, 8, np.random.default_rng(3))
    np.testing.assert_allclose(absolute_bases(got), expected, atol=1e-9)
    assert [t.reason for t in relative.step_many(instance, (), got)] == [
        t.reason for t in paper.step_many(instance, (), expected)
    ]
    with pytest.raises(ValueError, match="^relative_uniform: chooses the relative frame's"):
        Stow(relative_uniform="paper")
    with pytest.raises(ValueError, match="^relative_uniform: must be one of"):
        Stow(base_frame="relative", relative_uniform="search")


def test_gandis_flow_trains_and_plans_in_the_relative_frame(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=stow",
        "domain.base_frame=relative",
        "model=gandi",
        "model.family=flow",
        "eval.select_by=nll",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=2",
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    r = run(cfg, tmp_path / "run")
    assert r["family"] == "flow" and len(r["training"]["heldout_nll"]) == 2 and r["interleaved"]
    actions = np.load(next((tmp_path / "cache").glob("stow/*/episode_*.npz")))["on_actions"]
    assert np.all(actions[:, 2] >= RELATIVE_LOW[0] - 1e-9) and np.all(actions[:, 3] <= 0.0)  # learned in the frame
