"""A shared pybullet world: a Franka Panda and mass-0 boxes, with small verb_noun helpers.

Every helper takes the physics client id explicitly; nothing here touches pybullet's global
client. A world is built once per process and re-posed afterwards (a fresh world costs ~90 ms,
re-posing a body ~2 µs): ``cached_world(key, build)`` keeps one per (process id, key).

Facts about pybullet this module works around:

- ``resetBasePositionAndOrientation`` places the base's inertial frame, which on the Panda
  sits 5 cm above link 0; ``set_base_link_pose`` adds that offset back.
- ``performCollisionDetection`` misses contacts between two mass-0 bodies, so collisions are
  tested with ``getClosestPoints`` at distance 0.
- ``calculateInverseKinematics`` with joint limits converges slowly and without them breaks
  the limits; rounds of a few dozen iterations with ``restPoses`` set to the current solution,
  clipped to the real Panda limits after each round, converge well.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
import pybullet_data

from gandi_tasks.quiet_pybullet import pybullet

Vector = Sequence[float] | np.ndarray  # a position, an orientation or joint values

PANDA_URDF = "franka_panda/panda.urdf"
PANDA_ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
PANDA_FINGER_JOINTS = (9, 10)
PANDA_HAND_LINK = 8
PANDA_GRASP_LINK = 11  # panda_grasptarget, between the fingertips
PANDA_FINGER_MAX_OPENING = 0.04  # per finger; the gripper opens 0.08 m in all
# The robot's datasheet limits, tighter than the URDF's (joint 4 <= -0.07, joint 6 >= -0.02).
PANDA_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
PANDA_HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
# Panda link pairs that are not neighbours in the chain and can meet: hand and fingers
# against the upper arm, the wrist against the shoulder. (link 6, hand) always touches.
PANDA_SELF_COLLISION_PAIRS = tuple((a, b) for a in (PANDA_HAND_LINK, 9, 10) for b in (0, 1, 2, 3, 4)) + (
    (5, 0),
    (5, 1),
    (6, 0),
    (6, 1),
    (6, 2),
)

Pose = tuple[np.ndarray, np.ndarray]  # position (3,), quaternion xyzw (4,)
WorldT = TypeVar("WorldT")

_worlds: dict[tuple[int, str], object] = {}


def cached_world(key: str, build: Callable[[], WorldT]) -> WorldT:
    """The world for ``key`` in this process, built by ``build()`` on first use.

    Keyed by process id too, so a forked worker builds its own instead of sharing a client.
    """
    slot = (os.getpid(), key)
    if slot not in _worlds:
        _worlds[slot] = build()
    return _worlds[slot]  # type: ignore[return-value]


def connect_direct() -> int:
    """A new headless physics client; returns its id."""
    client = pybullet.connect(pybullet.DIRECT)
    if client < 0:
        raise RuntimeError("pybullet.connect(DIRECT) failed to create a physics client")
    pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    return client


def yaw_quaternion(yaw: float) -> np.ndarray:
    """Quaternion (xyzw) of a rotation by ``yaw`` radians about world z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


def load_panda(client: int, base_position: Vector, base_yaw: float) -> int:
    """Load the fixed-base Panda with link 0's frame at ``base_position``, rotated by ``base_yaw``."""
    robot = pybullet.loadURDF(PANDA_URDF, useFixedBase=True, physicsClientId=client)
    set_base_link_pose(client, robot, base_position, yaw_quaternion(base_yaw))
    return robot


def set_base_link_pose(client: int, body: int, position: Vector, orientation: Vector) -> None:
    """Place the base link's frame (not its inertial frame, which pybullet's reset uses)."""
    inertial_offset = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[3]
    shifted, _ = pybullet.multiplyTransforms(position, orientation, inertial_offset, (0, 0, 0, 1))
    pybullet.resetBasePositionAndOrientation(body, shifted, orientation, physicsClientId=client)


def create_box(client: int, half_extents: Vector, position: Vector, rgba: Vector = (0.8, 0.5, 0.2, 1.0)) -> int:
    """A static (mass-0) box body whose frame is its centre, placed at ``position``."""
    body = create_compound_box(client, [(half_extents, (0.0, 0.0, 0.0))], rgba)
    set_pose(client, body, position)
    return body


def create_compound_box(
    client: int, parts: Sequence[tuple[Vector, Vector]], rgba: Vector = (0.6, 0.6, 0.6, 1.0)
) -> int:
    """One static body made of axis-aligned boxes, each given as (half_extents, centre)."""
    half_extents = [list(h) for h, _ in parts]
    centres = [list(c) for _, c in parts]
    collision = pybullet.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * len(parts),
        halfExtents=half_extents,
        collisionFramePositions=centres,
        physicsClientId=client,
    )
    visual = pybullet.createVisualShapeArray(
        [pybullet.GEOM_BOX] * len(parts),
        halfExtents=half_extents,
        visualFramePositions=centres,
        rgbaColors=[list(rgba)] * len(parts),
        physicsClientId=client,
    )
    return pybullet.createMultiBody(0, collision, visual, physicsClientId=client)


BoxPart = tuple[tuple[float, float, float], tuple[float, float, float]]


def shelf_bin_parts(
    centre_x: float,
    inner_half_width: float,
    depth: float,
    thickness: float,
    floor_height: float,
    cover_clearance: float,
) -> list[BoxPart]:
    """(half_extents, centre) of a shelf bin's floor, back wall, side walls and cover, open at
    the front (y = 0): the inner space spans x in centre_x +- inner_half_width, y in [0, depth],
    z from the floor top ``floor_height`` up ``cover_clearance``; every part ``thickness`` thick."""
    t = thickness
    full_half_width = inner_half_width + t
    mid_y = half_y = (depth + t) / 2
    wall_z = floor_height + cover_clearance / 2
    return [
        ((full_half_width, half_y, t / 2), (centre_x, mid_y, floor_height - t / 2)),
        ((full_half_width, t / 2, cover_clearance / 2), (centre_x, depth + t / 2, wall_z)),
        ((t / 2, half_y, cover_clearance / 2), (centre_x - inner_half_width - t / 2, mid_y, wall_z)),
        ((t / 2, half_y, cover_clearance / 2), (centre_x + inner_half_width + t / 2, mid_y, wall_z)),
        ((full_half_width, half_y, t / 2), (centre_x, mid_y, floor_height + cover_clearance + t / 2)),
    ]


def remove_body(client: int, body: int) -> None:
    pybullet.removeBody(body, physicsClientId=client)


def set_pose(client: int, body: int, position: Vector, orientation: Vector = (0.0, 0.0, 0.0, 1.0)) -> None:
    """Move a body whose inertial frame is its base frame (true of bodies made by create_box)."""
    pybullet.resetBasePositionAndOrientation(body, position, orientation, physicsClientId=client)


def get_link_pose(client: int, body: int, link: int) -> Pose:
    """World pose of a link's frame, recomputed from the current joint positions."""
    state = pybullet.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
    return np.array(state[4]), np.array(state[5])


def set_joint_positions(client: int, body: int, joints: Sequence[int], values: Vector) -> None:
    for joint, value in zip(joints, values):
        pybullet.resetJointState(body, joint, float(value), physicsClientId=client)


def get_joint_positions(client: int, body: int, joints: Sequence[int]) -> np.ndarray:
    return np.array([s[0] for s in pybullet.getJointStates(body, joints, physicsClientId=client)])


def pairwise_collision(
    client: int, body_a: int, body_b: int, link_a: int | None = None, link_b: int | None = None
) -> bool:
    """True if the bodies (or the given links) touch or interpenetrate."""
    kwargs = {}
    if link_a is not None:
        kwargs["linkIndexA"] = link_a
    if link_b is not None:
        kwargs["linkIndexB"] = link_b
    return len(pybullet.getClosestPoints(body_a, body_b, 0.0, physicsClientId=client, **kwargs)) > 0


def self_collision(client: int, robot: int, link_pairs: Sequence[tuple[int, int]] = PANDA_SELF_COLLISION_PAIRS) -> bool:
    """True if any of the given link pairs of one body touch."""
    return any(pairwise_collision(client, robot, robot, a, b) for a, b in link_pairs)


def quaternion_angle(q1: np.ndarray, q2: np.ndarray) -> float:
    """Angle in radians of the rotation between two unit quaternions (xyzw)."""
    return float(2.0 * np.arccos(np.clip(abs(np.dot(q1, q2)), 0.0, 1.0)))


def link_pose_error(client: int, robot: int, link: int, position: Vector, orientation: Vector) -> tuple[float, float]:
    """(metres, radians) between the link's current pose and the target, by forward kinematics."""
    pos, quat = get_link_pose(client, robot, link)
    return float(np.linalg.norm(pos - np.asarray(position))), quaternion_angle(quat, np.asarray(orientation))


def inverse_kinematics(
    client: int,
    robot: int,
    position: Vector,
    orientation: Vector,
    seed: np.ndarray,
    *,
    link: int = PANDA_GRASP_LINK,
    rounds: int = 3,
    iterations: int = 50,
    position_tolerance: float = 3e-3,
    angle_tolerance: float = 0.1,
) -> np.ndarray | None:
    """Panda arm joints putting ``link`` at the target pose within tolerance, or None.

    Starts from ``seed`` and runs ``rounds`` of damped IK, each restarting from the previous
    round's solution (also its rest pose) clipped to the real limits. A solution is accepted
    only when forward kinematics puts the link within the tolerances. Leaves the arm at the
    last configuration tried; finger joints are not moved.
    """
    fingers = get_joint_positions(client, robot, PANDA_FINGER_JOINTS)
    lower = list(PANDA_LOWER) + [0.0, 0.0]
    upper = list(PANDA_UPPER) + [PANDA_FINGER_MAX_OPENING] * 2
    ranges = [u - lo for lo, u in zip(lower, upper)]
    q = np.clip(seed, PANDA_LOWER, PANDA_UPPER)
    for _ in range(rounds):
        set_joint_positions(client, robot, PANDA_ARM_JOINTS, q)
        solution = pybullet.calculateInverseKinematics(
            robot,
            link,
            position,
            orientation,
            lowerLimits=lower,
            upperLimits=upper,
            jointRanges=ranges,
            restPoses=list(q) + list(fingers),
            maxNumIterations=iterations,
            residualThreshold=1e-5,
            physicsClientId=client,
        )
        q = np.clip(np.array(solution[:7]), PANDA_LOWER, PANDA_UPPER)
        set_joint_positions(client, robot, PANDA_ARM_JOINTS, q)
        pos_err, ang_err = link_pose_error(client, robot, link, position, orientation)
        if pos_err <= position_tolerance and ang_err <= angle_tolerance:
            return q
    return None


# ---------------------------------------------------------------- analytic IK

# panda_py's closed-form IK (He & Liu 2021: joint 7 is the free parameter) solves for libfranka's
# default end effector in link 0's frame: the flange (panda_link8) plus 0.1034 m along its z
# axis, turned -45 degrees about it like panda_hand. panda_grasptarget sits 0.105 m out on the
# same axis with the same orientation, so the IK target is the grasp pose moved back this far.
# (panda_py's forward kinematics puts the end effector at 0.103 m instead; its IK is what
# counts here, and every solution is checked by pybullet's forward kinematics anyway.)
PANDA_EE_TO_GRASP_LINK = 0.105 - 0.1034


def matrix_from_pose(position: Vector, orientation: Vector) -> np.ndarray:
    """The 4 x 4 homogeneous transform of a pose (quaternion xyzw)."""
    transform = np.eye(4)
    transform[:3, :3] = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))
    transform[:3, 3] = position
    return transform


def base_link_pose(client: int, body: int) -> Pose:
    """World pose of the base link's frame (what ``set_base_link_pose`` placed)."""
    position, orientation = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    inertial_offset = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[3]
    back, _ = pybullet.multiplyTransforms((0, 0, 0), orientation, [-v for v in inertial_offset], (0, 0, 0, 1))
    return np.add(position, back), np.array(orientation)


def analytic_ik_target(client: int, robot: int, position: Vector, orientation: Vector) -> np.ndarray:
    """The end-effector pose (4 x 4, link 0's frame) panda_py's IK solves for, so that
    panda_grasptarget lands at the world pose (``position``, ``orientation``)."""
    inverse = pybullet.invertTransform(*base_link_pose(client, robot))
    target = matrix_from_pose(*pybullet.multiplyTransforms(*inverse, position, orientation))
    target[:3, 3] -= PANDA_EE_TO_GRASP_LINK * target[:3, 2]
    return target


@functools.cache
def analytic_ik_module():
    """panda_py, imported on first use (the pybullet IK needs none of it)."""
    import panda_py

    return panda_py


def within_limits(q: np.ndarray) -> bool:
    """The joints are numbers within the robot's datasheet limits."""
    return bool(np.all((q >= PANDA_LOWER) & (q <= PANDA_UPPER)))


def analytic_ik(target: np.ndarray, q_init: np.ndarray, q7: float, all_branches: bool = False) -> list[np.ndarray]:
    """Closed-form solutions for the end-effector pose ``target`` (``analytic_ik_target``) with
    joint 7 at ``q7``, within the datasheet limits: the one of ``q_init``'s branch (shoulder and
    wrist flips), or with ``all_branches`` those of all four, ``q_init``'s first."""
    ik = analytic_ik_module()
    q_init = np.asarray(q_init, float)
    if not all_branches:
        q = np.asarray(ik.ik(target, q_init, float(q7)))
        return [q] if within_limits(q) else []
    solutions = [q for q in np.asarray(ik.ik_full(target, q_init, float(q7))) if within_limits(q)]
    return sorted(solutions, key=lambda q: float(np.max(np.abs(q - q_init))))


def accept_joints(
    client: int,
    robot: int,
    q: np.ndarray,
    position: Vector,
    orientation: Vector,
    *,
    link: int = PANDA_GRASP_LINK,
    position_tolerance: float = 3e-3,
    angle_tolerance: float = 0.1,
) -> np.ndarray | None:
    """Pose the arm at ``q``; ``q`` if forward kinematics then puts ``link`` within the
    tolerances of the target pose (the acceptance test of ``inverse_kinematics``), else None."""
    pybullet.resetJointStatesMultiDof(robot, PANDA_ARM_JOINTS, [[float(v)] for v in q], physicsClientId=client)
    pos_err, ang_err = link_pose_error(client, robot, link, position, orientation)
    return q if pos_err <= position_tolerance and ang_err <= angle_tolerance else None
