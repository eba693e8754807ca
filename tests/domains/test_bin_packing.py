"""Bin packing with pybullet really running: placements checked by hand, dead ends, IK, instances,
greedy completion and the domain config (default 0.55 m x 0.3 m bin, x in [-0.275, 0.275]; the wide
1 m one where said)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet
import pytest
from omegaconf import OmegaConf

from gandi.core.errors import ConfigError
from gandi.plan.domains import make_planning_domain
from gandi_tasks import bin_packing as bp
from gandi_tasks import pybullet_world as pw
from gandi_tasks.seed_table_cache import load_table, table_path
from gandi_tasks.side_grasp import ANGLE_TOLERANCE, POSITION_TOLERANCE

CONF = Path(__file__).resolve().parents[2] / "conf" / "domain"


@pytest.fixture(scope="module")
def domain() -> bp.BinPacking:
    domain = bp.BinPacking()
    bp.bin_world(domain.geometry)  # build the world and its seed table once (a few seconds)
    return domain


@pytest.fixture()
def small() -> bp.BinPackingInstance:
    return bp.BinPackingInstance(seed=-1, n_obj=5, size=0.06)


@pytest.fixture()
def large() -> bp.BinPackingInstance:
    return bp.BinPackingInstance(seed=-1, n_obj=5, size=0.11)


def test_the_default_region_is_0_55_by_0_3_m(domain):
    np.testing.assert_array_equal(domain.action_low, [-0.275, 0.0])
    np.testing.assert_array_equal(domain.action_high, [0.275, 0.3])
    assert bp.bin_world(domain.geometry).geometry == bp.BinGeometry(0.55, 0.3)


def test_outside_bin_is_rejected(domain, small):
    for action in ([0.25, 0.15], [-0.25, 0.15], [0.0, 0.29], [0.0, 0.01], [-0.4, 0.15]):
        assert domain.step(small, (), action).reason == "outside_bin"
    for action in ([0.245, 0.15], [-0.245, 0.15]):  # touching the side edges of the region
        assert domain.step(small, (), action).reason != "outside_bin"


def test_objects_touching_the_side_edges_are_feasible(domain, large):
    for x, y in ([0.22, 0.175], [-0.22, 0.245]):  # footprint edge at x = +-0.275
        assert domain.step(large, (), [x, y]).feasible
        assert domain.step(large, (), [x + np.sign(x) * 0.01, y]).reason == "outside_bin"


def test_overlap_is_rejected(domain, small):
    state = domain.step(small, (), [0.0, 0.25]).state
    assert state is not None
    assert domain.step(small, state, [0.05, 0.22]).reason == "overlap"


def test_approach_blocked_by_an_object_in_front(domain, small):
    state = domain.step(small, (), [0.0, 0.06]).state
    assert state is not None
    assert domain.step(small, state, [0.08, 0.25]).reason == "approach_blocked"


def test_unreachable_back_corner_is_rejected_by_fast_and_reference_checks(domain, small):
    x, y = 0.245, 0.27  # behind the front row, within a hand half-width of the side wall (x = 0.325)
    assert domain.step(small, (), [x, y]).reason in ("no_ik", "arm_collision")
    assert domain.step(small, (), [0.2, y]).feasible  # the hand clear of the wall: reachable
    world = bp.bin_world(domain.geometry)
    world.set_objects((), small.size)
    assert bp.reference_arm_check(world, x, y, 0, np.random.default_rng(0), restarts=20).reason is not None


def test_fingers_against_a_touching_neighbour_collide(domain):
    instance = bp.BinPackingInstance(seed=-1, n_obj=5, size=0.05)
    state = domain.step(instance, (), [0.0, 0.25]).state
    assert state is not None
    assert domain.step(instance, state, [0.05, 0.25]).reason == "arm_collision"
    assert domain.step(instance, state, [0.15, 0.25]).feasible


def test_front_placement_makes_back_placement_a_dead_end(domain, small):
    back, front = [0.0, 0.25], [0.0, 0.06]
    assert domain.step(small, (), back).feasible
    after_front = domain.step(small, (), front).state
    assert after_front is not None
    assert not domain.step(small, after_front, back).feasible
    # placed the other way round, both fit
    after_back = domain.step(small, (), back).state
    assert domain.step(small, after_back, front).feasible


def test_accepted_ik_is_within_tolerance_by_forward_kinematics(domain, small):
    world = bp.bin_world(domain.geometry)
    world.set_objects((), small.size)
    for x, y in ([0.0, 0.25], [-0.2, 0.15], [0.2, 0.05]):
        check = bp.fast_arm_check(world, x, y, 0)
        assert check.reason is None
        assert np.all(check.joints >= pw.PANDA_LOWER) and np.all(check.joints <= pw.PANDA_UPPER)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, check.joints)
        pos_err, ang_err = pw.link_pose_error(
            world.client, world.robot, pw.PANDA_GRASP_LINK, bp.grasp_position(x, y), check.orientation
        )
        assert pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE


def test_step_many_agrees_with_step(domain, small):
    state = domain.step(small, (), [0.0, 0.06]).state
    actions = np.random.default_rng(3).uniform(domain.action_low, domain.action_high, (12, 2))
    many = domain.step_many(small, state, actions)
    assert [t.reason for t in many] == [domain.step(small, state, a).reason for a in actions]


def test_instances_are_deterministic_and_in_range(domain):
    for seed in range(12):
        instance = domain.instance(seed)
        assert instance == domain.instance(seed)
        assert instance.n_obj in domain.n_obj_choices
        assert domain.size_min[instance.n_obj] <= instance.size <= domain.size_max[instance.n_obj]
        omega = domain.omega(instance)
        assert omega.shape == domain.context_shape
        np.testing.assert_array_equal(omega, [instance.n_obj, instance.size])
        assert domain.instance_from_omega(seed, omega) == instance


def test_greedy_back_to_front_loop_solves_an_instance(domain):
    instance = domain.instance(1)
    state = domain.initial_state(instance)
    half = instance.size / 2
    candidates = [
        (x, y) for y in np.arange(0.3 - half, half, -0.01) for x in np.arange(-0.275 + half, 0.275 - half, 0.01)
    ]
    for x, y in candidates:
        if domain.is_goal(instance, state):
            break
        transition = domain.step(instance, state, np.array([x, y]))
        if transition.feasible:
            assert domain.heuristic(instance, transition.state) == domain.heuristic(instance, state) - 1
            state = transition.state
    assert domain.is_goal(instance, state)
    assert domain.heuristic(instance, state) == 0
    np.testing.assert_allclose(domain.context(instance, state), domain.omega(instance), rtol=1e-6)


def replay(domain: bp.BinPacking, instance: bp.BinPackingInstance, full: bp.State, start: bp.State) -> bp.State:
    """Step through ``full`` from ``start`` (its prefix), asserting every placement feasible."""
    assert full[: len(start)] == start
    state = start
    for placement in full[len(start) :]:
        transition = domain.step(instance, state, np.array(placement))
        assert transition.feasible, (placement, transition.reason)
        state = transition.state
    return state


def test_complete_finishes_solvable_instances_with_feasible_steps(domain, large):
    for instance in (large, domain.instance(2)):
        full = domain.complete(instance, ())
        assert full is not None and domain.is_goal(instance, replay(domain, instance, full, ()))
    partial = domain.step(large, (), [0.0, 0.245]).state
    full = domain.complete(large, partial)
    assert full is not None and domain.is_goal(large, replay(domain, large, full, partial))
    assert domain.complete(large, full) == full  # already a goal


def test_complete_returns_none_from_a_front_row_dead_end(domain, large):
    """Three 0.11 m objects against the front at x = -0.2, 0, 0.2 block the hand's corridor
    (+-0.10 m around the grasp, reaching past their 0.055 m halves) for every centre in the
    0.55 m region, and the 0.09 m gaps between them and the 0.02 m ones at the walls are too
    narrow: two of the five objects can never be placed."""
    state: bp.State = ()
    for x in (-0.2, 0.0, 0.2):
        state = domain.step(large, state, [x, 0.055]).state
        assert state is not None
    grid = np.stack(np.meshgrid(np.arange(-0.275, 0.275 + 1e-9, 0.005), np.arange(0.0, 0.3 + 1e-9, 0.005)), -1).reshape(
        -1, 2
    )
    assert all(r is not None for r in bp.numpy_rejection(grid, np.array(state), large.size, domain.geometry))
    assert domain.complete(large, state) is None
    assert domain.complete(large, ()) is not None  # the instance itself is solvable


def test_packing_orders_cover_the_same_grid_in_different_orders(domain, large):
    grids = {order: bp.packing_candidates(domain.geometry, large.size, order) for order in bp.PACKING_ORDERS}
    first = {order: tuple(np.round(g[0], 6)) for order, g in grids.items()}
    assert first == {
        "back_rows_left_to_right": (-0.22, 0.245),
        "back_rows_right_to_left": (0.22, 0.245),
        "columns_left_to_right": (-0.22, 0.245),
        "columns_right_to_left": (0.22, 0.245),
    }
    assert tuple(np.round(grids["back_rows_left_to_right"][1], 6)) == (-0.21, 0.245)  # along the back row
    assert tuple(np.round(grids["columns_left_to_right"][1], 6)) == (-0.22, 0.235)  # down the column
    rounded = [sorted(map(tuple, np.round(g, 6))) for g in grids.values()]
    assert all(r == rounded[0] for r in rounded)


def connected_clients() -> int:
    """Physics clients open in this process (pybullet's ids run below 1024)."""
    return sum(pybullet.isConnected(physicsClientId=i) for i in range(1024))


def test_world_is_built_once_per_process_and_geometry_and_re_posed_between_checks(domain):
    world = bp.bin_world(domain.geometry)
    clients = connected_clients()
    # an equal geometry's handle drives the same physics: objects posed through one are hit through the other
    again = bp.bin_world(bp.BinGeometry(0.55, 0.3))
    world.set_objects(((0.0, 0.25),), 0.05)
    assert bp.fast_arm_check(again, 0.05, 0.25, 1).reason == "arm_collision"  # fingers against the neighbour
    world.set_objects(((-0.15, 0.25),), 0.05)
    assert bp.fast_arm_check(again, 0.05, 0.25, 1).reason is None  # the neighbour moved away
    # re-posing leaves no trace: one scene's verdicts come back after scenes of other-sized objects
    # (bodies replaced) and of as many objects elsewhere (bodies moved)
    small, big, state = (
        bp.BinPackingInstance(-1, 5, 0.06),
        bp.BinPackingInstance(-1, 5, 0.11),
        ((0.0, 0.25), (-0.15, 0.2)),
    )
    # decided by pybullet, by the posed bodies' size too: (0.085, 0.25) would miss a 0.05 m object at
    # (0, 0.25), (-0.18, 0.14) would hit a 0.11 m one at (-0.15, 0.2)
    near = [[0.065, 0.25], [0.085, 0.25], [-0.09, 0.2], [0.09, 0.25], [-0.18, 0.14], [0.1, 0.1]]
    actions = np.vstack([np.random.default_rng(5).uniform(domain.action_low, domain.action_high, (16, 2)), near])
    verdicts = [t.reason for t in domain.step_many(small, state, actions)]
    assert verdicts[-6:] == ["arm_collision"] * 3 + [None] * 3
    for scene, size in ((((0.1, 0.245), (-0.2, 0.15)), 0.11), (((0.1, 0.25), (-0.1, 0.15)), 0.06), (state, 0.05)):
        world.set_objects(scene, size)
        assert [t.reason for t in domain.step_many(small, state, actions)] == verdicts
    assert domain.step(big, state, [0.115, 0.22]).reason == "arm_collision"  # a 0.06 m object would leave room
    assert [t.reason for t in domain.step_many(small, state, actions)] == verdicts
    assert connected_clients() == clients  # all of that in the one world: no new physics client
    # another geometry gets a world of its own, once
    wide = bp.bin_world(bp.WIDE_GEOMETRY)  # a second world (a few seconds) unless built earlier in this process
    clients_with_wide = connected_clients()
    assert clients_with_wide <= clients + 1 and wide.client != world.client
    assert max(ix for ix, _ in wide.seed_table) > max(ix for ix, _ in world.seed_table)  # a wider grid
    outside_default = [0.4, 0.15]
    assert domain.step(small, (), outside_default).reason == "outside_bin"
    assert bp.BinPacking.wide().step(small, (), outside_default).feasible
    assert bp.bin_world(bp.BinGeometry(1.0, 0.3)).client == wide.client
    assert connected_clients() == clients_with_wide


def test_the_configs_build_the_default_and_the_wide_domain():
    default = make_planning_domain(OmegaConf.load(CONF / "bin_packing.yaml"))
    wide = make_planning_domain(OmegaConf.load(CONF / "bin_packing_wide.yaml"))
    assert default.geometry == bp.BinGeometry(0.55, 0.3) and wide.geometry == bp.WIDE_GEOMETRY
    for built, expected in ((default, bp.BinPacking()), (wide, bp.BinPacking.wide())):
        assert (built.geometry, built.n_obj_choices, built.size_min, built.size_max) == (
            expected.geometry,
            expected.n_obj_choices,
            expected.size_min,
            expected.size_max,
        )


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("size_min", [0.1], r"domain\.size_min: needs one entry per domain\.n_obj_choices \(4\) \(got 1\)"),
        ("size_min", [0.03, 0.1, 0.09, 0.08], r"domain\.size_min: must be >= 0\.05 .*got 0\.03 for n_obj=5"),
        ("size_min", [0.13, 0.1, 0.09, 0.08], r"domain\.size_max: must be >= size_min \(0\.13\) for n_obj=5"),
        ("size_max", [0.12, 0.11, 0.10, 0.5], r"domain\.size_max: must fit the region .*got 0\.5 for n_obj=8"),
        ("width", 0.0, r"domain\.width: must be > 0"),
        ("depth", -0.3, r"domain\.depth: must be > 0"),
    ],
)
def test_bad_domain_config_values_name_the_key(key, value, message):
    cfg = OmegaConf.merge(OmegaConf.load(CONF / "bin_packing.yaml"), {key: value})
    with pytest.raises(ConfigError, match=message):
        make_planning_domain(cfg)


def test_the_seed_table_from_the_disk_cache_is_the_one_a_build_makes(domain):
    """The world's table went to this test run's cache (conftest); built afresh here, the
    table is the file's, seed for seed and bit for bit."""
    world = bp.bin_world(domain.geometry)
    path = table_path(f"bin_packing-{domain.geometry.world_key}", bp.SEED_TABLE_SOURCES)
    assert path is not None and path.is_file()
    cached, fresh = load_table(path), bp.build_seed_table(world)
    world.set_objects((), bp.MIN_SIZE)
    assert list(fresh) == list(cached)
    for cell, seeds in fresh.items():
        assert [b for _, b in seeds] == [b for _, b in cached[cell]]
        for (q, _), (r, _) in zip(seeds, cached[cell]):
            np.testing.assert_array_equal(q, r)
