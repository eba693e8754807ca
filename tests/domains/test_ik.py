"""The analytic Panda IK (panda_py's closed form, joint 7 free) against pybullet, no mocks: its
frames agree with pybullet's forward kinematics on the URDF the domains load, its solutions
respect the joint limits, and on fixed placements it misses no more grasps than the seeded
pybullet IK (against a restarted reference)."""

from __future__ import annotations

import numpy as np
import pytest

from gandi_tasks import bin_packing as bp
from gandi_tasks import pybullet_world as pw
from gandi_tasks import side_grasp as sg
from gandi_tasks.side_grasp import ANGLE_TOLERANCE, GRASP_ORIENTATIONS, IK_METHODS, POSITION_TOLERANCE


@pytest.fixture(scope="module")
def moved_panda() -> tuple[int, int]:
    """A Panda on its own client with link 0 off the origin, raised and turned (not the domains'
    yaw), so the base transform is really exercised."""
    client = pw.connect_direct()
    return client, pw.load_panda(client, (0.31, -0.72, 0.05), 0.4)


@pytest.fixture(scope="module")
def world() -> bp.BinWorld:
    return bp.bin_world(bp.DEFAULT_GEOMETRY)  # the bin packing world and its seed table (a few seconds)


def test_base_link_pose_is_what_set_base_link_pose_placed(moved_panda):
    client, robot = moved_panda
    position, orientation = pw.base_link_pose(client, robot)
    np.testing.assert_allclose(position, (0.31, -0.72, 0.05), atol=1e-7)
    assert pw.quaternion_angle(orientation, pw.yaw_quaternion(0.4)) < 1e-6


def test_analytic_solutions_reproduce_pybullets_forward_kinematics(moved_panda):
    """Poses of random configurations, by pybullet's FK of panda_grasptarget: the closed form at
    the configuration's joint 7 gives the configuration back, and nearly every branch it returns
    reaches the pose. (panda_py returns a few bogus branches, joint 2 at exactly 0, near
    singularities: ``analytic_solutions`` keeps only what pybullet's FK confirms.)"""
    client, robot = moved_panda
    rng = np.random.default_rng(0)
    recovered = branches = reaching = 0
    n = 200
    for _ in range(n):
        q = rng.uniform(pw.PANDA_LOWER, pw.PANDA_UPPER)
        pw.set_joint_positions(client, robot, pw.PANDA_ARM_JOINTS, q)
        position, orientation = pw.get_link_pose(client, robot, pw.PANDA_GRASP_LINK)
        target = pw.analytic_ik_target(client, robot, position, orientation)
        solutions = pw.analytic_ik(target, q, q[6], all_branches=True)
        recovered += any(np.max(np.abs(s - q)) < 1e-4 for s in solutions)  # pybullet's FK is float32-ish
        for s in solutions:
            assert pw.within_limits(s) and s[6] == pytest.approx(q[6])
            pw.set_joint_positions(client, robot, pw.PANDA_ARM_JOINTS, s)
            pos_err, ang_err = pw.link_pose_error(client, robot, pw.PANDA_GRASP_LINK, position, orientation)
            branches += 1
            reaching += pos_err < 1e-5 and ang_err < 1e-3  # arccos of a float32 quaternion: ~2e-4 rad is noise
        own = pw.analytic_ik(target, q, q[6])  # one solution, of q's own branch
        assert len(own) <= 1
        if own and any(np.max(np.abs(s - q)) < 1e-4 for s in solutions):
            assert np.max(np.abs(own[0] - q)) < 1e-4
    assert recovered >= 0.8 * n  # 83% here: the rest near a singularity (elbow almost straight), or a bogus branch
    assert reaching >= 0.95 * branches and branches > 2 * n


def test_an_out_of_reach_target_has_no_solution(moved_panda):
    client, robot = moved_panda
    target = pw.analytic_ik_target(client, robot, (2.0, 0.0, 0.4), GRASP_ORIENTATIONS[0])
    assert pw.analytic_ik(target, pw.PANDA_HOME, 0.0, all_branches=True) == []
    assert pw.analytic_ik(target, pw.PANDA_HOME, 0.0) == []


def test_solutions_that_break_the_datasheet_limits_are_dropped():
    assert not pw.within_limits(np.array([0.0, 0.0, 0.0, -0.05, 0.0, 1.0, 0.0]))  # joint 4 above -0.0698
    assert not pw.within_limits(np.full(7, np.nan))
    assert pw.within_limits(pw.PANDA_HOME)


def test_side_grasp_solutions_reach_the_grasp_within_limits(world):
    """Every solution ``analytic_solutions`` yields over the bin is within the limits and puts
    the grasp link on the target by pybullet's FK (the arm is left posed at it)."""
    world.set_objects((), bp.MIN_SIZE)
    client, robot = world.client, world.robot
    xs, ys = np.linspace(-0.25, 0.25, 6), np.linspace(0.03, 0.27, 5)
    yielded = 0
    for x in xs:
        for y in ys:
            position = sg.grasp_position(x, y)
            for q, orientation in sg.analytic_solutions(client, robot, position, bp.table_seeds(world, x, y)):
                yielded += 1
                assert pw.within_limits(q)
                np.testing.assert_array_equal(pw.get_joint_positions(client, robot, pw.PANDA_ARM_JOINTS), q)
                pos_err, ang_err = pw.link_pose_error(
                    client, robot, pw.PANDA_GRASP_LINK, position, GRASP_ORIENTATIONS[orientation]
                )
                assert pos_err < 1e-5 and ang_err < 1e-3
                assert pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE
    assert yielded > len(xs) * len(ys)


def test_the_analytic_check_returns_a_collision_free_grasp(world):
    world.set_objects(((0.05, 0.25),), 0.06)
    for x, y in ((-0.1, 0.2), (0.0, 0.1), (0.15, 0.25)):
        check = bp.fast_arm_check(world, x, y, 1, ik="analytic")
        assert check.reason is None and pw.within_limits(check.joints)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, check.joints)
        assert not world.arm_collides(1)
        pos_err, _ = pw.link_pose_error(
            world.client, world.robot, pw.PANDA_GRASP_LINK, sg.grasp_position(x, y), check.orientation
        )
        assert pos_err < 1e-5
    assert bp.fast_arm_check(world, 0.05, 0.25, 1, ik="analytic").reason == "arm_collision"  # inside the object


def test_an_unknown_ik_method_is_refused():
    with pytest.raises(ValueError, match=r"^ik: must be one of \['pybullet', 'analytic'\]"):
        bp.BinPacking(ik="ikfast")
    with pytest.raises(ValueError, match="^ik: "):
        sg.check_ik_method("pybullet ")


def checked_placements(n_instances: int, per_state: int, seed: int) -> list[tuple]:
    """(state, size, x, y) like those a search checks: per instance a state reached by a random
    number of random feasible placements (pybullet checks, as the domain before ``ik`` had), then
    up to ``per_state`` uniform placements that pass the numpy pre-checks."""
    domain = bp.BinPacking(ik="pybullet")
    rng = np.random.default_rng(seed)
    placements = []
    for s in range(n_instances):
        instance = domain.instance(s)
        state: bp.State = ()
        for _ in range(rng.integers(0, instance.n_obj)):
            feasible = [
                t.state
                for t in domain.step_many(instance, state, rng.uniform(domain.action_low, domain.action_high, (50, 2)))
                if t.feasible
            ]
            if not feasible:
                break
            state = feasible[0]
        xy = rng.uniform(domain.action_low, domain.action_high, (10 * per_state, 2))
        reasons = bp.numpy_rejection(xy, np.array(state, float).reshape(-1, 2), instance.size, domain.geometry)
        placements += [(state, instance.size, float(x), float(y)) for (x, y), r in zip(xy, reasons) if r is None][
            :per_state
        ]
    return placements


def test_on_fixed_placements_the_analytic_ik_misses_no_more_than_pybullets(world):
    """A placement is reference-feasible if either fast check passes (a checked collision-free
    grasp) or restarts of pybullet's IK find one. The restarts' share is the same for both
    methods, so the analytic check misses no more than the seeded pybullet check exactly when
    it passes at least as many of the placements the other one alone passes. (On 686 such
    placements: 22 only analytic, 5 only pybullet, when written. Hand-placed rows of 8 cm
    objects went the other way once, 7 against 2 of 271: pybullet's solutions, up to 3 mm off
    the grasp, clear a neighbour the exact pose touches.)"""
    placements = checked_placements(40, 30, 0)
    only = dict.fromkeys(IK_METHODS, 0)
    for state, size, x, y in placements:
        world.set_objects(state, size)
        passed = {ik: bp.fast_arm_check(world, x, y, len(state), ik=ik).reason is None for ik in IK_METHODS}
        for ik in IK_METHODS:
            only[ik] += passed[ik] and not all(passed.values())
    assert len(placements) > 600
    assert only["analytic"] >= only["pybullet"], only  # the misses of pybullet's >= the analytic's
