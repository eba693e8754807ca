"""A shared pybullet world: a Franka Panda and mass-0 boxes, with small verb_noun helpers.

Every helper takes the physics client id explicitly; nothing here touches pybullet's global
client. A world is built once per process and re-posed afterwards (a fresh world costs ~90 ms,
re-posing a body ~2 µs): ``cached_world(key, build)`` keeps one per (process id, key).

Facts about pybullet this module works around:

- ``resetBasePositionAndOrientation`` places the base's inertial frame, which on the Panda
  sits 5 cm above link 0; ``set_base_link_pose`` adds that offset back.
- ``performCollisionDetection`` misses contacts between two mass-0 bodies, so collisions are
  tested with ``getClosestPoints`` at distance 0. That tests each collider of body A against
  each of body B on its own (``contactPairTest``), so a body's query is the union of its
  links' queries (``ArmContacts`` asks links one by one).
- Every call copies pybullet's command struct, and arguments given as numpy arrays are parsed
  several times slower than tuples of floats (``plain``).
- ``calculateInverseKinematics`` with joint limits converges slowly and without them breaks
  the limits; rounds of a few dozen iterations with ``restPoses`` set to the current solution,
  clipped to the real Panda limits after each round, converge well.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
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


def set_base_link_pose(
    client: int, body: int, position: Vector, orientation: Vector, inertial_offset: Vector | None = None
) -> None:
    """Place the base link's frame (not its inertial frame, which pybullet's reset uses);
    ``inertial_offset`` is ``base_inertial_offset(client, body)``, when it was read already."""
    if inertial_offset is None:
        inertial_offset = base_inertial_offset(client, body)
    position, orientation = plain(position), plain(orientation)
    shifted, _ = pybullet.multiplyTransforms(position, orientation, inertial_offset, (0, 0, 0, 1))
    pybullet.resetBasePositionAndOrientation(body, shifted, orientation, physicsClientId=client)


def plain(v: Vector) -> tuple[float, ...]:
    """``v`` as a tuple of floats, the same numbers: pybullet parses those several times faster
    than numpy arrays."""
    return tuple(v.tolist()) if isinstance(v, np.ndarray) else tuple(v)


def base_inertial_offset(client: int, body: int) -> tuple[float, float, float]:
    """Where the base's inertial frame sits in the base link's frame."""
    return pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[3]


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


def collider_links(client: int, body: int) -> tuple[int, ...]:
    """The links of ``body`` (its base -1 included) that have a collision shape."""
    n = pybullet.getNumJoints(body, physicsClientId=client)
    return tuple(link for link in range(-1, n) if pybullet.getCollisionShapeData(body, link, physicsClientId=client))


def aabbs(client: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """(n, 2, 3) world AABBs (low, high corners) of the (body, link) pairs as posed now."""
    corners = [pybullet.getAABB(body, link, physicsClientId=client) for body, link in pairs]
    return np.array([v for low_high in corners for corner in low_high for v in corner]).reshape(-1, 2, 3)


def aabbs_near(a: np.ndarray, b: np.ndarray, slack: float) -> np.ndarray:
    """Bools, broadcast over the leading axes of AABBs ``a`` and ``b`` (..., 2, 3): the boxes come
    within ``slack`` of each other on every axis."""
    return np.all((a[..., 0, :] <= b[..., 1, :] + slack) & (b[..., 0, :] <= a[..., 1, :] + slack), axis=-1)


# A contact pybullet may report: (robot link, other body, the other body's link or None for all).
Contact = tuple[int, int, int | None]
CONTACT_SLACK = 0.01  # m; pybullet's AABBs hold the collision margins, this is on top of them
RECENT_CONTACTS = 2  # contacts ArmContacts asks first


@dataclass
class ArmContacts:
    """Whether a robot, as posed now, touches given bodies or itself: what ``pairwise_collision``
    on each body or ``self_collision`` answers, from fewer ``getClosestPoints`` queries.

    The contacts found last are asked first: one grasp's candidates mostly hit the same wall
    with the same link. Failing those, the bodies and then the self pairs are asked in order,
    each only if its AABB comes within CONTACT_SLACK of a link's: a body near one link is asked
    about that link only, a body near several about the whole robot (one query is cheaper than
    several). Of the links a whole-robot query finds touching, the one with the fewest hull
    vertices is remembered: a query that touches costs about in proportion to them (the
    penetration depth is searched over the hull). pybullet answers a body query pair by pair
    (each robot link against the body), so a hit on one pair is a hit of the body's query and
    the union of the links' queries is that query; shapes whose AABBs lie apart cannot touch.
    The answer is therefore the same; only queries that cannot hit, or need not be asked, are
    skipped.
    """

    client: int
    robot: int
    self_pairs: Sequence[tuple[int, int]] = PANDA_SELF_COLLISION_PAIRS
    links: tuple[int, ...] = field(init=False)
    recent: list[Contact] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        self.links = collider_links(self.client, self.robot)
        self._vertices = {
            link: pybullet.getMeshData(self.robot, link, physicsClientId=self.client)[0] for link in self.links
        }
        slot = {link: i for i, link in enumerate(self.links)}
        self._pair_slots = np.array([(slot[a], slot[b]) for a, b in self.self_pairs], dtype=int).reshape(-1, 2).T

    def touches(self, bodies: Sequence[int]) -> bool:
        """True if the robot touches one of ``bodies`` or itself (a self pair)."""
        for contact in self.recent:
            if (contact[1] == self.robot or contact[1] in bodies) and self._touch(contact):
                self._remember(contact)
                return True
        found = self._first_contact(bodies)
        if found is not None:
            self._remember(found)
        return found is not None

    def _remember(self, contact: Contact) -> None:
        if self.recent and self.recent[0] == contact:
            return
        self.recent = [contact, *(c for c in self.recent if c != contact)][:RECENT_CONTACTS]

    def _touch(self, contact: Contact) -> bool:
        """``pairwise_collision`` of the contact's pair."""
        link, body, body_link = contact
        if body_link is None:
            points = pybullet.getClosestPoints(self.robot, body, 0.0, linkIndexA=link, physicsClientId=self.client)
        else:
            points = pybullet.getClosestPoints(
                self.robot, body, 0.0, linkIndexA=link, linkIndexB=body_link, physicsClientId=self.client
            )
        return len(points) > 0

    def _first_contact(self, bodies: Sequence[int]) -> Contact | None:
        """A touching contact, bodies in order, then the self pairs; None if none touches."""
        links = aabbs(self.client, [(self.robot, link) for link in self.links])
        if len(bodies):
            near = aabbs_near(aabbs(self.client, [(body, -1) for body in bodies])[:, None], links[None], CONTACT_SLACK)
            for b in np.flatnonzero(near.any(axis=1)).tolist():
                found = self._body_contact(bodies[b], np.flatnonzero(near[b]).tolist())
                if found is not None:
                    return found
        a, b = self._pair_slots
        for p in np.flatnonzero(aabbs_near(links[a], links[b], CONTACT_SLACK)).tolist():
            contact = (self.self_pairs[p][0], self.robot, self.self_pairs[p][1])
            if self._touch(contact):
                return contact
        return None

    def _body_contact(self, body: int, near: list[int]) -> Contact | None:
        """A touching contact of ``body`` with the robot, whose links of slots ``near`` are the ones near it."""
        if len(near) == 1:
            contact = (self.links[near[0]], body, None)
            return contact if self._touch(contact) else None
        points = pybullet.getClosestPoints(self.robot, body, 0.0, physicsClientId=self.client)
        if not points:
            return None
        return (min((point[3] for point in points), key=self._vertices.__getitem__), body, None)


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


def base_link_pose(client: int, body: int) -> Pose:
    """World pose of the base link's frame (what ``set_base_link_pose`` placed)."""
    position, orientation = plain_base_link_pose(client, body)
    return np.array(position), np.array(orientation)


PlainPose = tuple[tuple[float, ...], tuple[float, ...]]  # a Pose as tuples of floats (``plain``)


def plain_base_link_pose(client: int, body: int) -> PlainPose:
    """``base_link_pose`` as tuples of floats."""
    position, orientation = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    inertial_offset = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[3]
    back, _ = pybullet.multiplyTransforms((0, 0, 0), orientation, [-v for v in inertial_offset], (0, 0, 0, 1))
    return tuple(p + b for p, b in zip(position, back)), tuple(orientation)


def inverse_base_link_pose(client: int, robot: int) -> PlainPose:
    """The inverse of ``base_link_pose``: the world in link 0's frame."""
    position, orientation = pybullet.invertTransform(*plain_base_link_pose(client, robot))
    return tuple(position), tuple(orientation)


def analytic_ik_target(
    client: int, robot: int, position: Vector, orientation: Vector, base_inverse: PlainPose | None = None
) -> np.ndarray:
    """The end-effector pose (4 x 4, link 0's frame) panda_py's IK solves for, so that
    panda_grasptarget lands at the world pose (``position``, ``orientation``); ``base_inverse``
    is ``inverse_base_link_pose``, when it was read already."""
    inverse = inverse_base_link_pose(client, robot) if base_inverse is None else base_inverse
    (x, y, z), quaternion = pybullet.multiplyTransforms(*inverse, plain(position), plain(orientation))
    m = pybullet.getMatrixFromQuaternion(quaternion)  # row-major rotation; column 2 is the approach
    d = PANDA_EE_TO_GRASP_LINK
    return np.array(
        [
            [m[0], m[1], m[2], x - d * m[2]],
            [m[3], m[4], m[5], y - d * m[5]],
            [m[6], m[7], m[8], z - d * m[8]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@functools.cache
def analytic_ik_module():
    """panda_py, imported on first use (the pybullet IK needs none of it)."""
    import panda_py

    return panda_py


def within_limits(q: np.ndarray) -> bool:
    """The joints are numbers within the robot's datasheet limits."""
    return bool(((q >= PANDA_LOWER) & (q <= PANDA_UPPER)).all())


def rows_within_limits(q: np.ndarray) -> np.ndarray:
    """``within_limits`` of each row of q (..., 7)."""
    return np.all((q >= PANDA_LOWER) & (q <= PANDA_UPPER), axis=-1)


def analytic_ik(target: np.ndarray, q_init: np.ndarray, q7: float, all_branches: bool = False) -> list[np.ndarray]:
    """Closed-form solutions for the end-effector pose ``target`` (``analytic_ik_target``) with
    joint 7 at ``q7``, within the datasheet limits: the one of ``q_init``'s branch (shoulder and
    wrist flips), or with ``all_branches`` those of all four, ``q_init``'s first."""
    ik = analytic_ik_module()
    q_init = np.asarray(q_init, float)
    if not all_branches:
        q = np.asarray(ik.ik(target, q_init, float(q7)))
        return [q] if within_limits(q) else []
    return list(nearest_first(np.asarray(ik.ik_full(target, q_init, float(q7)))[None], q_init[None, None])[0])


def own_branch_ik(targets: Sequence[np.ndarray], seeds: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``analytic_ik(target, seed, seed[6])`` for each (target, seed) at once: the (n, 7) solutions
    and (n,) bools, whether each is within the limits (else it is no solution)."""
    ik = analytic_ik_module()
    q = np.array([ik.ik(target, seed, float(seed[6])) for target, seed in zip(targets, seeds)]).reshape(-1, 7)
    return q, rows_within_limits(q)


def all_branches_ik(
    targets: Sequence[np.ndarray], seeds: Sequence[np.ndarray], q7s: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """``analytic_ik(target, seed, q7, all_branches=True)`` for each (target, seed, q7) at once: the
    solutions in the order of the calls and each call's own order, (m, 7), and (m,) indices of
    the call each came from."""
    ik = analytic_ik_module()
    branches = np.array([ik.ik_full(t, s, float(q7)) for t, s, q7 in zip(targets, seeds, q7s)]).reshape(-1, 4, 7)
    rows, kept = nearest_first(branches, np.asarray(seeds, float).reshape(-1, 1, 7))
    return rows, np.nonzero(kept)[0]


def nearest_first(branches: np.ndarray, inits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per call, its branches (c, b, 7) within the limits, sorted (stably) by their largest joint
    difference to the call's initial joints (c, 1, 7): the rows in call order, (m, 7), and the
    (c, b) mask of which sorted slots hold one."""
    valid = rows_within_limits(branches)
    keys = np.where(valid, np.abs(branches - inits).max(axis=-1), np.inf)
    calls, order = np.arange(len(branches))[:, None], np.argsort(keys, axis=1, kind="stable")
    kept = valid[calls, order]
    return branches[calls, order][kept], kept


# Within this of a tolerance, ``joints_accepted``'s plain float arithmetic could round a decision
# differently from numpy's: such a pose is decided as ``accept_joints`` decides it.
ACCEPTANCE_EDGE = 1e-9


def pose_arm(client: int, robot: int, q: np.ndarray) -> None:
    """Put the arm joints at ``q`` (as ``accept_joints`` does)."""
    pybullet.resetJointStatesMultiDof(robot, PANDA_ARM_JOINTS, q[:, None].tolist(), physicsClientId=client)


def joints_accepted(
    client: int,
    robot: int,
    q: np.ndarray,
    position: Sequence[float],
    orientation: Sequence[float],
    position_tolerance: float,
    angle_tolerance: float,
    link: int = PANDA_GRASP_LINK,
) -> bool:
    """``accept_joints(...) is not None``: pose the arm at ``q``; whether forward kinematics then
    puts ``link`` within the tolerances of the target pose. The errors are taken with plain
    floats (numpy's per-call cost on 3-vectors is most of the test's); they differ from
    numpy's by a few roundings at most, far below ACCEPTANCE_EDGE."""
    pose_arm(client, robot, q)
    return pose_accepted(client, robot, position, orientation, position_tolerance, angle_tolerance, link)


def pose_accepted(
    client: int,
    robot: int,
    position: Sequence[float],
    orientation: Sequence[float],
    position_tolerance: float,
    angle_tolerance: float,
    link: int = PANDA_GRASP_LINK,
) -> bool:
    """``joints_accepted`` of the arm as posed now."""
    state = pybullet.getLinkState(robot, link, computeForwardKinematics=True, physicsClientId=client)
    pos_err = math.dist(state[4], position)
    (a, b, c, d), (e, f, g, h) = state[5], orientation
    ang_err = 2.0 * math.acos(min(abs(a * e + b * f + c * g + d * h), 1.0))
    if abs(pos_err - position_tolerance) > ACCEPTANCE_EDGE and abs(ang_err - angle_tolerance) > ACCEPTANCE_EDGE:
        return pos_err <= position_tolerance and ang_err <= angle_tolerance
    pos_err, ang_err = link_pose_error(client, robot, link, position, orientation)
    return pos_err <= position_tolerance and ang_err <= angle_tolerance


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
