"""Experience collection and its cache: labelled episodes, reuse, extension, corruption."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.line_domain import LineDomain

from gandi.config.settings import RunSettings
from gandi.core.errors import ConfigError
from gandi.plan.domains import make_planning_domain
from gandi.plan.experience import Episode, ExperienceError, labelled_actions, n_draws
from gandi.run.planning import collect_experience, experience_cache

DOMAIN = LineDomain(min_step=0.6)  # 20% of samples feasible: ~40% of searches succeed in 20 samples


@pytest.fixture
def cfg(compose_cfg, tmp_path):
    return RunSettings.from_config(
        compose_cfg(
            f"collect.cache_dir={tmp_path / 'cache'}",
            "planner.budget.max_samples=20",
            "collect.progress_every_seconds=1000",
            "eval.repetitions=20",
        )
    )


def test_collect_labels_episodes_and_counts_failures(cfg):
    episodes, cache = collect_experience(cfg, DOMAIN, 5)
    assert len(episodes) == 5 and cache.n_success == 5
    failed = cache.manifest["failed_seeds"]
    assert len(failed) > 0  # the budget is tight enough that some searches fail
    seeds = [e.seed for e in episodes]
    assert seeds == sorted(seeds) and not set(seeds) & set(failed)
    assert cache.manifest["next_seed"] == len(seeds) + len(failed)
    for e in episodes:
        # on-target actions walk from 0 into the goal interval [3, 4]
        assert 3.0 <= e.on_actions.sum() <= 4.0
        np.testing.assert_allclose(e.on_contexts[:, 0], np.concatenate([[0.0], np.cumsum(e.on_actions[:-1, 0])]))
    data = labelled_actions(episodes)
    assert data.n_on == sum(len(e.on_actions) for e in episodes) and data.context_shape == (1,)


def test_the_cache_is_reused_and_extended_not_recomputed(cfg):
    first, cache = collect_experience(cfg, DOMAIN, 3)
    files_before = {p.name: p.stat().st_mtime_ns for p in cache.dir.glob("episode_*.npz")}
    more, cache = collect_experience(cfg, DOMAIN, 6)
    assert [e.seed for e in more[:3]] == [e.seed for e in first]
    for e_old, e_new in zip(first, more):
        np.testing.assert_array_equal(e_old.off_actions, e_new.off_actions)
    after = {p.name: p.stat().st_mtime_ns for p in cache.dir.glob("episode_*.npz")}
    assert all(after[name] == t for name, t in files_before.items())  # old files untouched
    assert len(after) == 6
    again, _ = collect_experience(cfg, DOMAIN, 4)  # fewer: served from the cache
    assert [e.seed for e in again] == [e.seed for e in more[:4]]


def test_the_key_follows_the_settings(cfg, compose_cfg, tmp_path):
    other = RunSettings.from_config(
        compose_cfg(f"collect.cache_dir={tmp_path / 'cache'}", "planner.budget.max_samples=21")
    )
    assert experience_cache(cfg, DOMAIN).key != experience_cache(other, DOMAIN).key
    assert experience_cache(cfg, DOMAIN).key == experience_cache(cfg, DOMAIN).key
    batching = RunSettings.from_config(
        compose_cfg(
            f"collect.cache_dir={tmp_path / 'cache'}", "planner.budget.max_samples=20", "+domain.sampler_lookahead=64"
        )
    )
    # learned-sampler batching changes no search
    assert experience_cache(batching, DOMAIN).key == experience_cache(cfg, DOMAIN).key


def test_episodes_keep_their_draws_and_files_from_before_them_still_load(cfg, tmp_path):
    episodes, cache = collect_experience(cfg, DOMAIN, 2)
    for e, entry in zip(episodes, cache.manifest["episodes"]):
        assert e.draws is not None and entry["n_draws"] == len(e.draws)
        assert int(e.draws.feasible.sum()) == len(e.on_actions) + len(e.off_actions)  # the tree's edges
        assert len(e.draws) > int(e.draws.feasible.sum())  # and the draws it dropped
    assert n_draws(episodes) == sum(len(e.draws) for e in episodes if e.draws is not None)
    e = Episode.from_file(cache.dir / cache.manifest["episodes"][0]["file"])  # read back
    assert e.draws is not None and e.draws.action_checks is not None and episodes[0].draws is not None
    np.testing.assert_array_equal(e.draws.action_checks, np.zeros(len(e.draws)))  # the line makes no arm check
    assert episodes[0].draws.action_checks is not None and len(episodes[0].draws.action_checks) == len(e.draws)
    old = tmp_path / "episode_old.npz"  # format 1: the edges only
    e = episodes[0]
    np.savez(old, seed=np.int64(e.seed), omega=e.omega, s0=e.s0, on_contexts=e.on_contexts,
             on_actions=e.on_actions, off_contexts=e.off_contexts, off_actions=e.off_actions)  # fmt: skip
    loaded = Episode.from_file(old)
    assert loaded.draws is None and n_draws([loaded, *episodes]) is None
    np.testing.assert_array_equal(loaded.off_actions, e.off_actions)


def test_a_corrupted_episode_is_named(cfg):
    _, cache = collect_experience(cfg, DOMAIN, 2)
    victim = sorted(cache.dir.glob("episode_*.npz"))[1]
    victim.write_bytes(victim.read_bytes()[:50])
    with pytest.raises(ExperienceError, match=str(victim)):
        collect_experience(cfg, DOMAIN, 2)


def test_a_corrupted_manifest_is_named(cfg):
    _, cache = collect_experience(cfg, DOMAIN, 1)
    cache.manifest_path.write_text(cache.manifest_path.read_text()[:20])
    with pytest.raises(ExperienceError, match="manifest.json: corrupt manifest"):
        collect_experience(cfg, DOMAIN, 1)


def test_a_foreign_manifest_is_named(cfg):
    _, cache = collect_experience(cfg, DOMAIN, 1)
    m = json.loads(cache.manifest_path.read_text())
    cache.manifest_path.write_text(json.dumps({**m, "key": "0" * 16}))
    with pytest.raises(ExperienceError, match="not the manifest of experience key"):
        collect_experience(cfg, DOMAIN, 1)


def test_evaluation_seeds_must_not_overlap_training(compose_cfg, tmp_path):
    cfg = RunSettings.from_config(
        compose_cfg(f"collect.cache_dir={tmp_path}", "planner.budget.max_samples=20", "eval.seed_start=3")
    )
    with pytest.raises(ConfigError, match=r"eval.seed_start: its instance seeds overlap collect.seed_start's"):
        collect_experience(cfg, DOMAIN, 5)


def test_a_cache_opens_by_its_folder_and_a_renamed_one_is_refused(cfg, tmp_path):
    from gandi.plan.experience import ExperienceCache

    _, cache = collect_experience(cfg, DOMAIN, 2)
    opened = ExperienceCache.open(cache.dir)
    assert opened.key == cache.key and [e.seed for e in opened.load(2)] == [e.seed for e in cache.load(2)]
    renamed = cache.dir.with_name("elsewhere")
    cache.dir.rename(renamed)
    with pytest.raises(ExperienceError, match="not the folder's name"):
        ExperienceCache.open(renamed)
    with pytest.raises(ExperienceError, match="no such file"):
        ExperienceCache.open(tmp_path / "nothing")


@pytest.mark.parametrize(
    "overrides, key",
    [
        ((), "dfcf4eef3feef07d"),  # bin packing as the paper conditions it (on omega)
        (("model=sir",), "ee6646d78f730fa3"),  # sir asks for the state context: the domain.context=state cache
        (("domain=stow",), "9ceb77b3f9e0ae8d"),
        (("domain=reconfiguration",), "0def10f7f859b16b"),
    ],
)
def test_existing_caches_keep_their_keys(compose_cfg, overrides, key):
    """Keys the caches on disk were written under (main at 47aee33): a setting added since at its
    default (planner.budget.max_checks, model.domain_context) must not orphan them."""
    run = RunSettings.from_config(compose_cfg(*overrides))
    assert experience_cache(run, make_planning_domain(run.domain)).key == key
