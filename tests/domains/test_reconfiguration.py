"""The reconfiguration domain with pybullet really running: the reach goal, moves and their
reasons, the region without IK, instances, the uniform sampler and a breadth-first solve."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, search
from gandi_tasks import pybullet_world as pw
from gandi_tasks import reconfiguration as rc
from gandi_tasks.side_grasp import ANGLE_TOLERANCE, POSITION_TOLERANCE

TARGET = (0.0, rc.TARGET_Y)
# obstacle 0 stands right in front of the target; 1-4 line the right wall, front to back
SCENE = ((0.0, 0.2), (0.32, 0.03), (0.32, 0.1), (0.32, 0.17), (0.32, 0.24))
BACK_LEFT = (-0.27, 0.33)  # in the corner where the arm would hit the bin


@pytest.fixture(scope="module")
def domain() -> rc.Reconfiguration:
    rc.reconfiguration_world()  # build the world and its seed table once (~5 s)
    return rc.Reconfiguration()


@pytest.fixture()
def blocked() -> rc.ReconfigurationInstance:
    return rc.ReconfigurationInstance(-1, SCENE, TARGET)


def move(choice: int, x: float, y: float) -> np.ndarray:
    return np.array([float(choice), x, y])


def with_obstacle(state: rc.State, i: int, xy: rc.Placement) -> rc.State:
    return state[:i] + (xy,) + state[i + 1 :]


def test_goal_blocked_by_an_obstacle_in_front_and_clear_once_it_is_moved_aside(domain, blocked):
    assert not domain.is_goal(blocked, SCENE)
    assert domain.heuristic(blocked, SCENE) == 1.0
    assert list(domain.blocking(blocked, SCENE).corridor) == [True, False, False, False, False]
    aside = with_obstacle(SCENE, 0, (0.18, 0.3))
    assert domain.is_goal(blocked, aside)
    assert domain.heuristic(blocked, aside) == 0.0
    # moved back along the same line it still blocks
    assert not domain.is_goal(blocked, with_obstacle(SCENE, 0, (0.0, 0.05)))


def test_an_obstacle_outside_the_corridor_blocks_by_touching_the_arm(domain):
    # the arm comes from the base at the left front: an obstacle at its left-front meets every
    # stored configuration for a target right of the middle, although the corridor is clear
    state = with_obstacle(SCENE, 0, (-0.075, 0.025))
    instance = rc.ReconfigurationInstance(-1, state, (0.1, rc.TARGET_Y))
    found = domain.blocking(instance, state)
    assert not found.corridor.any() and found.touching[:, 0].all()
    assert not domain.is_goal(instance, state) and domain.heuristic(instance, state) == 1.0
    far = with_obstacle(state, 0, (-0.3, 0.3))
    assert domain.is_goal(instance, far)


def test_the_aabb_pre_check_misses_no_contact(domain):
    world = rc.reconfiguration_world()
    rng = np.random.default_rng(5)
    configs = rc.target_configs(world, TARGET)
    for _ in range(30):
        state = rc.draw_obstacles(rng, TARGET)
        found = domain.blocking(rc.ReconfigurationInstance(-1, state, TARGET), state)
        world.pose_scene(state, TARGET)
        for c, (joints, _, _) in enumerate(configs):
            pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, joints)
            touching = [pw.pairwise_collision(world.client, world.robot, body) for body in world.obstacle_bodies]
            assert list(found.touching[c] | found.corridor) == list(np.array(touching) | found.corridor)


def test_stored_target_configurations_grasp_the_target_within_tolerance(domain):
    world = rc.reconfiguration_world()
    configs = rc.target_configs(world, TARGET)
    assert 1 <= len(configs) <= rc.MAX_TARGET_CONFIGS
    for joints, orientation, aabbs in configs:
        assert np.all(joints >= pw.PANDA_LOWER) and np.all(joints <= pw.PANDA_UPPER)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, joints)
        pos_err, ang_err = pw.link_pose_error(
            world.client,
            world.robot,
            pw.PANDA_GRASP_LINK,
            rc.grasp_position(*TARGET),
            rc.GRASP_ORIENTATIONS[orientation],
        )
        assert pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE
        assert aabbs.shape[1:] == (2, 3) and np.all(aabbs[:, 0] <= aabbs[:, 1])
    # targets beyond the arm's reach at the back right have none, and are never a goal
    far_right = (0.3, rc.TARGET_Y)
    assert rc.target_configs(world, far_right) == []
    unreachable = rc.ReconfigurationInstance(-1, SCENE, far_right)
    assert not domain.is_goal(unreachable, with_obstacle(SCENE, 0, (-0.3, 0.05)))
    assert domain.heuristic(unreachable, SCENE) == rc.N_OBSTACLES + 1


def test_moving_an_obstacle_changes_only_its_pose(domain, blocked):
    transition = domain.step(blocked, SCENE, move(0, 0.18, 0.3))
    assert transition.feasible and transition.reason is None
    assert transition.state == with_obstacle(SCENE, 0, (0.18, 0.3))


def test_a_blocked_in_obstacle_cannot_be_picked(domain, blocked):
    # obstacle 2 stands behind obstacle 1; once 1 is moved away, 2 can go
    assert domain.step(blocked, SCENE, move(2, -0.2, 0.05)).reason == "pick_approach_blocked"
    freed = domain.step(blocked, SCENE, move(1, -0.2, 0.05)).state
    assert freed is not None
    assert domain.step(blocked, freed, move(2, 0.18, 0.3)).feasible


def test_the_target_blocks_the_corridor_to_an_obstacle_beside_it(domain):
    state = ((-0.3, 0.05),) + SCENE[1:4] + ((0.1, 0.375),)  # obstacle 4 at the back, beside the target
    next_to_target = rc.ReconfigurationInstance(-1, state, TARGET)
    assert domain.step(next_to_target, state, move(4, 0.0, 0.1)).reason == "pick_approach_blocked"
    target_elsewhere = rc.ReconfigurationInstance(-1, state, (-0.15, rc.TARGET_Y))
    assert domain.step(target_elsewhere, state, move(4, 0.0, 0.1)).feasible


def test_placements_outside_overlapping_or_behind_an_obstacle_are_refused(domain, blocked):
    assert domain.step(blocked, SCENE, move(0, 0.34, 0.2)).reason == "outside_bin"
    assert domain.step(blocked, SCENE, move(0, 0.0, 0.39)).reason == "outside_bin"
    assert domain.step(blocked, SCENE, move(0, 0.3, 0.07)).reason == "overlap"  # obstacles 1 and 2
    assert domain.step(blocked, SCENE, move(0, 0.03, 0.34)).reason == "overlap"  # the target
    assert domain.step(blocked, SCENE, move(0, 0.32, 0.3)).reason == "approach_blocked"  # behind 1-4
    assert domain.step(blocked, SCENE, move(0, 0.25, 0.1)).reason == "approach_blocked"  # beside them


def test_the_moved_obstacle_does_not_block_its_own_placement(domain, blocked):
    # straight behind its old pose, and overlapping it: the obstacle has been lifted
    assert domain.step(blocked, SCENE, move(0, 0.0, 0.3)).feasible
    assert domain.step(blocked, SCENE, move(0, 0.01, 0.21)).feasible


def test_the_back_left_corner_has_no_collision_free_ik(domain, blocked):
    assert domain.step(blocked, SCENE, move(0, *BACK_LEFT)).reason in ("no_ik", "arm_collision")
    world = rc.reconfiguration_world()
    world.pose_scene((), None)
    reference = rc.reference_arm_check(world, *BACK_LEFT, None, np.random.default_rng(0), restarts=20)
    assert reference.reason == "arm_collision"  # IK solutions exist, but the arm hits the bin
    assert rc.fast_arm_check(world, 0.0, 0.2, None).reason is None
    xs, ys = rc.seed_grid_axes()
    reached = {(float(xs[i]), float(ys[j])): bool(seeds) for (i, j), seeds in world.seed_table.items()}
    assert not any(ok for (x, y), ok in reached.items() if x < -0.24 and y > 0.29)  # the empty corner
    assert not any(ok for (x, y), ok in reached.items() if x > 0.21 and y > 0.32)  # beyond reach
    assert 0.8 < np.mean(list(reached.values())) < 0.9


def test_an_obstacle_in_the_no_ik_corner_cannot_be_picked(domain):
    state = with_obstacle(SCENE, 0, BACK_LEFT)
    instance = rc.ReconfigurationInstance(-1, state, TARGET)
    assert domain.step(instance, state, move(0, 0.0, 0.1)).reason in ("pick_no_ik", "pick_arm_collision")
    assert domain.step(instance, state, move(1, -0.2, 0.05)).feasible


def test_step_many_agrees_with_step_and_checks_the_choice(domain):
    instance = domain.instance(1_000_000)
    state = domain.initial_state(instance)
    actions = domain.uniform_sampler().sample(domain.context(instance, state), 30, np.random.default_rng(3))
    many = domain.step_many(instance, state, actions)
    assert [t.reason for t in many] == [domain.step(instance, state, a).reason for a in actions]
    assert [t.state for t in many] == [domain.step(instance, state, a).state for a in actions]
    for bad in (5.0, -1.0, 1.5):
        with pytest.raises(ValueError, match="obstacle index"):
            domain.step(instance, state, np.array([bad, 0.0, 0.1]))


def test_instances_are_deterministic_and_follow_the_rules(domain):
    half = rc.OBSTACLE_SIZE / 2
    for seed in (1_000_000, 1_000_001, 1_000_002):
        instance = domain.instance(seed)
        assert instance == domain.instance(seed)
        obstacles = np.array(instance.obstacles)
        assert obstacles.shape == (rc.N_OBSTACLES, 2)
        assert np.all(obstacles - half >= rc.REGION_LOW) and np.all(obstacles + half <= rc.REGION_HIGH)
        gaps = np.max(np.abs(obstacles[:, None] - obstacles[None]), axis=-1) + np.eye(len(obstacles))
        assert np.all(gaps >= rc.OBSTACLE_SIZE)
        assert np.all(np.max(np.abs(obstacles - instance.target), axis=1) >= (rc.OBSTACLE_SIZE + rc.TARGET_SIZE) / 2)
        assert instance.target[1] == rc.TARGET_Y
        assert domain.heuristic(instance, instance.obstacles) >= domain.min_blockers
        plan = rc.greedy_reconfigure(domain, instance)
        assert plan is not None and len(plan) >= domain.min_blockers
        context = domain.context(instance, domain.initial_state(instance))
        assert context.shape == domain.context_shape == (6, 2) and context.dtype == np.float32
        omega = domain.omega(instance)
        assert omega.shape == (12,) and omega.dtype == np.float64
        assert domain.instance_from_omega(seed, omega) == instance
    assert domain.instance(1_000_000) != domain.instance(1_000_001)
    with pytest.raises(ValueError, match="omega"):
        domain.instance_from_omega(0, np.zeros(10))


def test_greedy_plans_replay_to_a_goal_with_the_heuristic_a_lower_bound(domain):
    instance = domain.instance(1_000_003)
    plan = rc.greedy_reconfigure(domain, instance)
    state = domain.initial_state(instance)
    assert len(plan) >= domain.heuristic(instance, state)
    for action in plan:
        state = domain.step(instance, state, action).state
        assert state is not None
    assert domain.is_goal(instance, state) and domain.heuristic(instance, state) == 0.0


def test_uniform_sampler_shape_ranges_and_choices(domain):
    sampler = domain_uniform_sampler(domain)
    assert isinstance(sampler, rc.UniformReconfigurationSampler)
    actions = sampler.sample(np.zeros(domain.context_shape), 500, np.random.default_rng(0))
    assert actions.shape == (500, 3)
    choices = actions[:, 0]
    assert np.all(choices == np.round(choices)) and set(choices.astype(int)) == set(range(domain.n_choices))
    counts = np.bincount(choices.astype(int))
    assert counts.min() > 500 / domain.n_choices * 0.7
    xy = actions[:, 1:]
    assert np.all(xy >= domain.action_low) and np.all(xy <= domain.action_high)
    assert domain.action_low.shape == domain.action_high.shape == (2,)
    assert np.ptp(xy, axis=0) == pytest.approx(domain.action_high - domain.action_low, abs=0.02)
    again = sampler.sample(np.zeros(domain.context_shape), 500, np.random.default_rng(0))
    np.testing.assert_array_equal(actions, again)


def test_breadth_first_search_with_the_uniform_sampler_solves_an_easy_instance(domain, blocked):
    result = search(
        domain,
        blocked,
        domain.uniform_sampler(),
        np.random.default_rng(0),
        k=3,
        policy="bfs",
        budget=Budget(max_samples=600),
    )
    assert result.success and result.stats.stop == "goal"
    state = domain.initial_state(blocked)
    for action in result.plan:
        assert action.shape == (3,)
        state = domain.step(blocked, state, action).state
    assert state == result.nodes[result.goal].state and domain.is_goal(blocked, state)


def test_moving_a_non_blocker_is_a_no_progress_move_and_the_search_counts_them(domain, blocked):
    sideways = domain.step(blocked, SCENE, move(1, 0.2, 0.05))  # a wall-side obstacle to the right front
    assert sideways.feasible and domain.heuristic(blocked, sideways.state) == domain.heuristic(blocked, SCENE) == 1.0
    aside = domain.step(blocked, SCENE, move(0, 0.18, 0.3))  # the blocker out of the corridor
    assert aside.feasible and domain.heuristic(blocked, aside.state) == 0.0
    result = search(
        domain,
        domain.instance(1_000_000),
        domain.uniform_sampler(),
        np.random.default_rng(0),
        k=3,
        policy="bfs",
        budget=Budget(max_samples=300),
    )
    nodes = result.nodes
    assert result.stats.no_progress == sum(n.h == nodes[n.parent].h for n in nodes[1:]) > 0


def test_seeded_searches_are_identical(domain):
    instance = domain.instance(1_000_000)

    def run() -> tuple:
        result = search(
            domain,
            instance,
            domain.uniform_sampler(),
            np.random.default_rng(7),
            k=3,
            policy="bfs",
            budget=Budget(max_samples=150),
        )
        stats = result.stats.to_dict()
        for clock in ("seconds", "cpu_seconds", "sampler_seconds", "transition_seconds"):
            stats.pop(clock)
        return [(n.state, n.parent, None if n.action is None else tuple(n.action)) for n in result.nodes], stats

    first = run()
    assert len(first[0]) > 5 and first[1]["sampled_actions"] > 0
    assert run() == first


def test_domain_pickles_and_the_world_is_cached_per_process(domain):
    clone = pickle.loads(pickle.dumps(domain))
    assert clone.min_blockers == domain.min_blockers
    assert clone.is_goal(rc.ReconfigurationInstance(-1, SCENE, TARGET), with_obstacle(SCENE, 0, (0.18, 0.3)))
    assert rc.reconfiguration_world() is rc.reconfiguration_world()
    with pytest.raises(ValueError, match="min_blockers"):
        rc.Reconfiguration(min_blockers=0)


def test_complete_reaches_a_goal_from_the_initial_and_from_a_later_state(domain):
    instance = domain.instance(1_000_000)
    goal = domain.complete(instance, domain.initial_state(instance))
    assert goal is not None and domain.is_goal(instance, goal)
    plan = rc.greedy_reconfigure(domain, instance)
    later = domain.step(instance, domain.initial_state(instance), plan[0]).state
    assert later is not None
    assert domain.is_goal(instance, domain.complete(instance, later))
