"""A run's identities derived from the roles its schema declares: each key is in the identities
its role names, the cache keys on disk keep their values, and old configs are migrated once."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from gandi.config import identity
from gandi.config.identity import migrated
from gandi.config.settings import RunSettings, learn_settings
from gandi.core.declare import ROLE_IDENTITIES, Identity, Role
from gandi.run.planning import instance_dir
from gandi.run.resume import changed_keys
from gandi.run.uniform_cache import untrained_key


def test_a_role_decides_which_identities_a_key_is_in(compose_cfg):
    plain = OmegaConf.to_container(compose_cfg("domain=reconfiguration"), resolve=True)
    instances = identity.instance_fields(plain["domain"])
    assert "min_blockers" in instances and not {"budget", "train_epochs", "sampler_buffer"} & set(instances)
    experience = identity.experience_fields(plain["domain"], plain["planner"], 0)["domain"]
    assert {"budget", "train_epochs", "min_blockers"} <= set(experience) and "sampler_buffer" not in experience
    untrained = identity.untrained_fields(plain)
    assert "eval.repetitions" in untrained and "domain.sampler_buffer" in untrained
    assert not {"eval.workers", "train.episodes", "collect.cache_dir", "collect.seed_stride"} & set(untrained)
    assert ROLE_IDENTITIES[Role.BOOKKEEPING] == frozenset() and ROLE_IDENTITIES[Role.PROBLEM] == frozenset(Identity)


def test_a_key_added_since_is_left_out_of_older_caches_at_its_absent_value(compose_cfg):
    plain = OmegaConf.to_container(compose_cfg(), resolve=True)
    assert plain["domain"]["context"] == "omega" and plain["planner"]["budget"]["max_checks"] is None
    experience = identity.experience_fields(plain["domain"], plain["planner"], 0)
    assert "context" not in experience["domain"] and "max_checks" not in experience["planner"]["budget"]
    assert "domain.context" in identity.untrained_fields(plain)  # the untrained results came after the key
    checked = OmegaConf.to_container(compose_cfg("planner.budget.max_checks=100"), resolve=True)
    assert (
        identity.experience_fields(checked["domain"], checked["planner"], 0)["planner"]["budget"]["max_checks"] == 100
    )


def test_the_clock_is_in_the_experience_key_only_beside_a_seconds_budget(compose_cfg):
    """planner.budget.clock qualifies planner.budget.seconds: with no seconds budget it changes
    no search, so the experience caches made before it keep their keys; so do those collected
    under a seconds budget on the wall clock, as every search was before the key."""

    def experience(*overrides: str) -> dict:
        plain = OmegaConf.to_container(compose_cfg(*overrides), resolve=True)
        return identity.experience_fields(plain["domain"], plain["planner"], 0)["planner"]["budget"]

    assert "clock" not in experience() and "clock" not in experience("planner.budget.clock=wall")
    assert experience("planner.budget.seconds=5")["clock"] == "cpu"
    assert "clock" not in experience("planner.budget.seconds=5", "planner.budget.clock=wall")


@pytest.mark.parametrize(
    "overrides, instances, untrained",
    [
        (("model.family=gan",), "21ddfaa81857a204", "d4f1cbeb66fc5b8f"),  # the default before gandi's flow
        ((), "21ddfaa81857a204", "e3209d8c15575060"),
        (("model=uniform",), "21ddfaa81857a204", "6e5bfa2225f4935a"),
        (("model=uniform", "eval.planner_seeds=3"), "21ddfaa81857a204", "660cca67fcaf3935"),
        (("domain=stow",), "9d946a121186ffd1", "4ade322242827839"),
        (("domain=reconfiguration", "planner=bfs"), "fd034bda33e1d466", "ba67bd39ed8a8f0c"),
    ],
)
def test_existing_instance_and_untrained_caches_keep_their_keys(compose_cfg, overrides, instances, untrained):
    """The instance keys of main at 41d2e03, before the roles were declared: a change here orphans
    caches on disk. The untrained keys changed on purpose with ``planner.budget.clock``: uniform
    results stored before it lack their searches' CPU seconds."""
    cfg = compose_cfg(*overrides)
    run = RunSettings.from_config(cfg)
    run_dir = instance_dir(run)
    assert run_dir is not None and (run_dir.name, untrained_key(run.resolved)) == (instances, untrained)


def test_the_training_fingerprint_takes_whole_groups_and_a_seeds_own_first_seed(compose_cfg):
    shared = learn_settings(compose_cfg("seed=3", "collect.shared_across_seeds=true")).resume_fingerprint()
    assert set(shared) == {"domain", "model", "arch", "optim", "seed", "train.batch_size", "train.episodes"}
    own = learn_settings(compose_cfg("seed=3")).resume_fingerprint()
    assert own == {**shared, "collect.first_seed": "30000"}
    schedule = learn_settings(compose_cfg("train.max_epochs=7", "train.progress_every_seconds=1")).resume_fingerprint()
    assert schedule == learn_settings(compose_cfg()).resume_fingerprint()


def test_an_old_config_is_migrated_once_to_the_keys_added_since(compose_cfg):
    current = OmegaConf.to_container(compose_cfg("domain=stow"), resolve=True)
    old = {**current, "domain": {k: v for k, v in current["domain"].items() if k not in ("ik", "uniform_placements")}}
    old["collect"] = {k: v for k, v in current["collect"].items() if k != "shared_across_seeds"}
    new = migrated(old)
    assert (new["domain"]["ik"], new["domain"]["uniform_placements"]) == ("pybullet", "box")
    assert new["collect"]["shared_across_seeds"] is True and "ik" not in old["domain"]  # a copy
    toy = OmegaConf.to_container(compose_cfg("domain=toy_gmm"), resolve=True)
    assert migrated(toy) == toy  # the toy's schema has none of the domain keys added since


def test_a_finished_run_of_another_ik_is_another_run(compose_cfg):
    """A config from before domain.ik solved IK with pybullet: not a finished analytic run, but a pybullet one."""
    current = RunSettings.from_config(compose_cfg("domain=reconfiguration")).resolved
    old = {**current, "domain": {k: v for k, v in current["domain"].items() if k != "ik"}}
    assert changed_keys(old, current) == ["domain.ik"]
    pybullet = RunSettings.from_config(compose_cfg("domain=reconfiguration", "domain.ik=pybullet")).resolved
    assert changed_keys(old, pybullet) == []


@pytest.mark.parametrize("generator", [None, "epoch_170.pt"])
def test_a_finished_run_that_spelled_the_proposal_twice_is_the_same_run(compose_cfg, generator):
    """Runs before 2026-12-21 wrote model.proposal beside model.generator: read back, the
    removed key is dropped, and the run is the one that names only model.generator."""
    current = RunSettings.from_config(compose_cfg("model=sir")).resolved
    current = {**current, "model": {**current["model"], "generator": generator}}
    old = {**current, "model": {**current["model"], "proposal": "uniform" if generator is None else "generator"}}
    assert "proposal" not in migrated(old)["model"] and "proposal" in old["model"]  # a copy
    assert changed_keys(old, current) == []
