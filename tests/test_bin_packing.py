"""Bin packing with pybullet really running: placements checked by hand, dead ends, IK, instances."""

from __future__ import annotations

import numpy as np
import pytest

from tasks import bin_packing as bp
from tasks import pybullet_world as pw


@pytest.fixture(scope="module")
def domain() -> bp.BinPacking:
    bp.bin_world()  # build the world and its seed table once (a few seconds)
    return bp.BinPacking()


@pytest.fixture()
def small() -> bp.BinPackingInstance:
    return bp.BinPackingInstance(seed=-1, n_obj=5, size=0.06)


def test_outside_bin_is_rejected(domain, small):
    for action in ([0.48, 0.15], [0.0, 0.29], [0.0, 0.01], [-0.6, 0.15]):
        assert domain.step(small, (), action).reason == "outside_bin"


def test_overlap_is_rejected(domain, small):
    state = domain.step(small, (), [0.0, 0.25]).state
    assert state is not None
    assert domain.step(small, state, [0.05, 0.22]).reason == "overlap"


def test_approach_blocked_by_an_object_in_front(domain, small):
    state = domain.step(small, (), [0.0, 0.06]).state
    assert state is not None
    assert domain.step(small, state, [0.08, 0.25]).reason == "approach_blocked"


def test_unreachable_back_corner_is_rejected_by_fast_and_reference_checks(domain, small):
    x, y = 0.47, 0.27  # behind the front row, within a hand half-width of the side wall
    assert domain.step(small, (), [x, y]).reason in ("no_ik", "arm_collision")
    world = bp.bin_world()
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
    world = bp.bin_world()
    world.set_objects((), small.size)
    for x, y in ([0.0, 0.25], [-0.3, 0.15], [0.35, 0.05]):
        check = bp.fast_arm_check(world, x, y, 0)
        assert check.reason is None
        assert np.all(check.joints >= pw.PANDA_LOWER) and np.all(check.joints <= pw.PANDA_UPPER)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, check.joints)
        pos_err, ang_err = pw.link_pose_error(world.client, world.robot, pw.PANDA_GRASP_LINK,
                                              bp.grasp_position(x, y), check.orientation)
        assert pos_err <= bp.POSITION_TOLERANCE and ang_err <= bp.ANGLE_TOLERANCE


def test_step_many_agrees_with_step(domain, small):
    state = domain.step(small, (), [0.0, 0.06]).state
    actions = np.random.default_rng(3).uniform(domain.action_low, domain.action_high, (12, 2))
    many = domain.step_many(small, state, actions)
    assert [t.reason for t in many] == [domain.step(small, state, a).reason for a in actions]


def test_instances_are_deterministic_and_in_range(domain):
    for seed in range(12):
        instance = domain.instance(seed)
        assert instance == domain.instance(seed)
        assert instance.n_obj in bp.N_OBJ_CHOICES
        assert bp.SIZE_MIN <= instance.size <= bp.SIZE_MAX[instance.n_obj]
        omega = domain.omega(instance)
        assert omega.shape == domain.context_shape
        np.testing.assert_array_equal(omega, [instance.n_obj, instance.size])
        assert domain.instance_from_omega(seed, omega) == instance


def test_greedy_back_to_front_loop_solves_an_instance(domain):
    instance = domain.instance(1)
    state = domain.initial_state(instance)
    half = instance.size / 2
    candidates = [(x, y) for y in np.arange(0.3 - half, half, -0.01) for x in np.arange(-0.5 + half, 0.5 - half, 0.01)]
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


def test_world_is_cached_per_process(domain):
    assert bp.bin_world() is bp.bin_world()
