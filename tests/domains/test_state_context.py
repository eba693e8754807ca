"""State-conditioned contexts (``domain.context=state``) for bin packing and stow, with pybullet
really checking placements: the context follows the placements while omega does not, the
configured shape follows the choice, a uniform search does not see the choice, a bad value is a
ConfigError, and a short GANDI run trains and evaluates on state contexts."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from gandi.config.settings import RunSettings
from gandi.core.errors import ConfigError
from gandi.plan.domains import make_planning_domain
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, search
from gandi.run.job import run
from gandi.run.planning import experience_cache
from gandi_tasks import bin_packing as bp
from gandi_tasks import stow as st

SEED = 3


def domains(compose_cfg, name: str) -> dict[str, object]:
    """The domain built from the composed config, per context choice (which checks the shape)."""
    return {
        context: make_planning_domain(compose_cfg(f"domain={name}", f"domain.context={context}").domain)
        for context in ("omega", "state")
    }


@pytest.fixture(scope="module")
def bin_instance() -> bp.BinPackingInstance:
    return bp.BinPacking().instance(SEED)


@pytest.fixture(scope="module")
def stow_instance() -> st.StowInstance:
    return st.Stow().instance(SEED)  # builds the stow world and its seed table once (~11 s)


# ---------------------------------------------------------------- shapes and config


@pytest.mark.parametrize(
    "name, shapes",
    [
        ("bin_packing", {"omega": (2,), "state": (26,)}),
        ("bin_packing_wide", {"omega": (2,), "state": (26,)}),
        ("stow", {"omega": (10, 2), "state": (18, 3)}),
    ],
)
def test_the_configured_shape_follows_the_context_choice(compose_cfg, name, shapes):
    for context, shape in shapes.items():
        cfg = compose_cfg(f"domain={name}", f"domain.context={context}")
        assert tuple(cfg.domain.context_shape) == shape
        assert tuple(make_planning_domain(cfg.domain).context_shape) == shape
    assert compose_cfg(f"domain={name}").domain.context == "omega"  # the paper's, by default


@pytest.mark.parametrize("name", ["bin_packing", "stow"])
@pytest.mark.parametrize("value", ["foo", "State"])
def test_a_bad_context_names_the_key_and_writes_nothing(compose_cfg, tmp_path, name, value):
    cfg = compose_cfg(f"domain={name}", f"domain.context={value}", f"collect.cache_dir={tmp_path / 'cache'}")
    with pytest.raises(ConfigError, match=r"domain\.context: must be one of \['omega', 'state'\]"):
        run(cfg, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["bin_packing", "stow"])
def test_a_null_context_is_refused_by_the_schema(compose_cfg, name):
    with pytest.raises(ConfigCompositionException, match=r"domain\.context=null"):
        compose_cfg(f"domain={name}", "domain.context=null")


def test_a_stale_shape_table_names_the_context(compose_cfg):
    cfg = compose_cfg("domain.context=state", "domain.n_obj_choices=[5,6,7,9]")
    with pytest.raises(
        ConfigError,
        match=r"domain\.context_shape: bin_packing produces contexts of shape \[29\] with "
        r"domain\.context=state .*domain\.context_shapes\.state.*\(got \[26\]\)",
    ):
        make_planning_domain(cfg.domain)


def test_the_tasks_refuse_a_bad_context():
    with pytest.raises(ValueError, match=r"^context: must be one of"):
        bp.BinPacking(context="states")
    with pytest.raises(ValueError, match=r"^context: must be one of"):
        st.Stow(context=None)


def test_state_episodes_get_their_own_experience_cache(compose_cfg, tmp_path):
    caches = {
        c: experience_cache(
            RunSettings.from_config(compose_cfg(f"domain.context={c}", f"collect.cache_dir={tmp_path}")),
            bp.BinPacking(),
        )
        for c in ("omega", "state")
    }
    assert caches["omega"].dir != caches["state"].dir
    assert caches["state"].fields["domain"]["context"] == "state"
    assert "context_shapes" not in caches["state"].fields["domain"]  # the table is not a key; the shape in use is


# ---------------------------------------------------------------- contexts along a solution


def test_bin_packing_state_context_fills_one_slot_per_placement(compose_cfg, bin_instance):
    built = domains(compose_cfg, "bin_packing")
    omega_domain, state_domain = built["omega"], built["state"]
    solution = state_domain.complete(bin_instance, ())
    assert solution is not None and len(solution) == bin_instance.n_obj
    omega = omega_domain.context(bin_instance, ())
    state, before = (), state_domain.context(bin_instance, ())
    assert before.shape == state_domain.context_shape == (26,) and before.dtype == np.float32
    np.testing.assert_array_equal(before, np.concatenate([omega, np.zeros(24, np.float32)]))
    for depth, (x, y) in enumerate(solution):
        transition = state_domain.step(bin_instance, state, np.array([x, y]))
        assert transition.feasible, (depth, x, y)
        state = transition.state
        after = state_domain.context(bin_instance, state)
        slot = slice(2 + 3 * depth, 5 + 3 * depth)
        changed = np.flatnonzero(after != before)
        assert set(changed) <= set(range(slot.start, slot.stop)) and 2 + 3 * depth + 2 in changed  # the mask
        np.testing.assert_allclose(after[slot], [x, y, 1.0], atol=1e-6)
        assert after[2 + 2 :: 3].sum() == depth + 1  # masks: one per placed object
        np.testing.assert_array_equal(omega_domain.context(bin_instance, state), omega)  # omega ignores placements
        np.testing.assert_array_equal(after[:2], omega)
        before = after
    assert state_domain.is_goal(bin_instance, state)


def test_stow_state_context_fills_one_row_per_placement(compose_cfg, stow_instance):
    built = domains(compose_cfg, "stow")
    omega_domain, state_domain = built["omega"], built["state"]
    omega = omega_domain.context(stow_instance, ())
    root = state_domain.context(stow_instance, ())
    assert root.shape == state_domain.context_shape == (18, 3) and root.dtype == np.float32
    np.testing.assert_array_equal(root[:10, :2], omega)
    assert np.all(root[:10, 2] == st.OBSTACLE_KIND) and not root[10:].any()
    # a feasible first placement, from one of greedy stow's bases
    x, y = st.greedy_stow(stow_instance.obstacles)[0]
    actions = [np.array([x, y, x - dx, y - dy]) for dx, dy in st.GREEDY_BASE_OFFSETS]
    child = next(t.state for t in state_domain.step_many(stow_instance, (), np.array(actions)) if t.feasible)
    after = state_domain.context(stow_instance, child)
    rows, cols = np.nonzero(after != root)
    assert set(rows) == {10} and 2 in cols  # exactly the first object's row, its kind column among them
    np.testing.assert_allclose(after[10], [x, y, st.OBJECT_KIND], atol=1e-6)
    np.testing.assert_array_equal(omega_domain.context(stow_instance, child), omega)
    np.testing.assert_array_equal(st.context_obstacles(after), st.context_obstacles(omega))


# ---------------------------------------------------------------- the uniform search ignores it


def uniform_tree(domain, instance, max_samples: int):
    result = search(
        domain,
        instance,
        domain_uniform_sampler(domain),
        np.random.default_rng(7),
        k=3,
        policy="dfs",
        budget=Budget(max_samples=max_samples),
        reconsider=True,
        reconsider_penalty=0.5,
    )
    return result, [(n.parent, n.state, None if n.action is None else tuple(n.action)) for n in result.nodes]


@pytest.mark.parametrize("name, max_samples", [("bin_packing", 300), ("stow", 60)])
def test_a_uniform_search_is_the_same_under_both_contexts(compose_cfg, bin_instance, stow_instance, name, max_samples):
    instance = bin_instance if name == "bin_packing" else stow_instance
    built = domains(compose_cfg, name)
    (omega_result, omega_tree), (state_result, state_tree) = (
        uniform_tree(built[c], instance, max_samples) for c in ("omega", "state")
    )
    assert len(omega_tree) > 3  # the search got somewhere
    assert state_tree == omega_tree
    assert state_result.stats.sampled_actions == omega_result.stats.sampled_actions
    assert (state_result.success, state_result.goal, state_result.stats.expansions) == (
        omega_result.success,
        omega_result.goal,
        omega_result.stats.expansions,
    )
    # while the stored contexts (what episodes keep) are the state ones
    assert state_result.nodes[1].context.shape == tuple(built["state"].context_shape)
    assert any(not np.array_equal(a.context, b.context) for a, b in zip(state_result.nodes[1:], state_result.nodes[2:]))


# ---------------------------------------------------------------- end to end


def test_gandi_trains_and_evaluates_on_state_contexts(compose_cfg, tmp_path):
    cache = tmp_path / "cache"
    cfg = compose_cfg(
        "domain=bin_packing",
        "model=gandi",
        "model.family=gan",  # the paper's GANDI, whose epochs are chosen by trials
        "domain.context=state",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=2",
        "eval.select_trials=2",
        "eval.select_every=1",
        "planner.budget.max_samples=50",
        "train.histograms=false",
        f"collect.cache_dir={cache}",
    )
    r = run(cfg, tmp_path / "run")
    assert r["experience"]["episodes"] == 2 and r["repetitions"] == 2
    assert 0.0 <= r["success_rate"] <= 1.0 and len(r["selection"]) == 2  # epochs 1 and 2 tested
    assert r["training"]["n_on_target"] >= 2 * 5
    (key_dir,) = (cache / "bin_packing").iterdir()
    manifest = json.loads((key_dir / "manifest.json").read_text())
    assert manifest["fields"]["domain"]["context"] == "state"
    episode = np.load(key_dir / manifest["episodes"][0]["file"])
    assert episode["on_contexts"].shape[1:] == (26,)
    assert np.array_equal(episode["on_contexts"][:, 4::3].sum(axis=1), np.arange(len(episode["on_contexts"])))
    assert list(OmegaConf.load(tmp_path / "run" / "config_resolved.yaml").domain.context_shape) == [26]
