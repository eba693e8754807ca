"""A conservative collision pre-test of the hand and fingers at a side grasp, for stow's arm check.

An analytic IK candidate matters to an arm check only if pybullet's forward kinematics accepts
it: its grasp link within POSITION_TOLERANCE and ANGLE_TOLERANCE of the target pose. The hand
and the fingers are rigid with the grasp link (the fingers stand at a fixed opening), so a point
of theirs at offset v from the grasp link stands at most e_p + 2 sin(e_a / 2) |v| from where the
exact target puts it, for grasp errors e_p and e_a. Spheres inscribed in the links' collision
hulls (which pybullet's shapes contain: a hull's collision margin only enlarges it) that reach
into a box of the scene (BOX_ROUNDING inside pybullet's, whose edges are rounded) by more than
that, and by PRETEST_SLACK more, meet the box: the candidate collides, and pybullet need not be
asked. ``GraspPretest.verdict`` tests the spheres once per grasp position; its ``GraspVerdict``
names the orientations where this holds at the tolerances themselves (``doomed``: every accepted
candidate collides) and, with ``GraspKinematics`` (panda_py's forward kinematics calibrated onto
pybullet's grasp link), proves a candidate colliding at its own errors without posing the arm.
Only "collides" is ever concluded.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gandi_tasks import pybullet_world as pw
from gandi_tasks.quiet_pybullet import pybullet

PRETEST_SLACK = 1e-3  # m: a sphere must overlap a box by this much more than the bound (pybullet's GJK/EPA)
BOX_ROUNDING = 1e-3  # m: pybullet rounds a box's edges with its collision margin
SPHERE_GRID = 0.005  # m: the grid of candidate sphere centres in a link's hull
MIN_RADIUS = 3e-3  # m: spheres whose radius less the slack is smaller are dropped


def read_obj(path: str) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """The vertices (n, 3) and faces (0-based vertex indices) of a Wavefront .obj mesh."""
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            words = line.split()
            if words and words[0] == "v":
                vertices.append([float(w) for w in words[1:4]])
            elif words and words[0] == "f":
                faces.append(tuple(int(w.split("/")[0]) - 1 for w in words[1:]))
    return np.array(vertices, float).reshape(-1, 3), faces


def face_planes(vertices: np.ndarray, faces: Sequence[tuple[int, ...]]) -> tuple[np.ndarray, np.ndarray] | None:
    """Unit outward normals (f, 3) and offsets (f,) of a closed mesh's face planes (a point x
    is on a face's inner side where n . x <= d), or None unless each face's winding and the
    side of the vertices' centroid agree on which side is out. The intersection of these inner
    half-spaces lies inside the mesh's solid, and so inside its vertices' convex hull."""
    tri = np.array([f[:3] for f in faces], dtype=int)
    a, b, c = vertices[tri[:, 0]], vertices[tri[:, 1]], vertices[tri[:, 2]]
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1)
    keep = length > 1e-12
    normals, a = normals[keep] / length[keep, None], a[keep]
    offsets = np.einsum("ij,ij->i", normals, a)
    centroid_side = normals @ vertices.mean(axis=0) - offsets
    if not (np.all(centroid_side < 0) or np.all(centroid_side > 0)):
        return None
    sign = -1.0 if centroid_side[0] > 0 else 1.0
    return normals * sign, offsets * sign


def inscribed_spheres(
    vertices: np.ndarray, normals: np.ndarray, offsets: np.ndarray, step: float = SPHERE_GRID
) -> tuple[np.ndarray, np.ndarray]:
    """Centres (s, 3) on a ``step`` grid over the vertices' box and the radii (s,) of the largest
    spheres about them inside every face's inner half-space (those of positive radius)."""
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    axes = [np.arange(lo + step / 2, hi, step) for lo, hi in zip(low, high)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    radii = (offsets[None, :] - grid @ normals.T).min(axis=1)
    inside = radii > 0
    return grid[inside], radii[inside]


def spread_out(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A few of the spheres, largest first, each centred outside the kept ones (any subset is as
    sound: fewer spheres only find fewer collisions)."""
    kept: list[int] = []
    for i in np.argsort(-radii, kind="stable").tolist():
        if all(np.linalg.norm(centres[i] - centres[k]) >= radii[k] for k in kept):
            kept.append(i)
    return centres[kept], radii[kept]


def rotation(quaternion: Sequence[float]) -> np.ndarray:
    """The 3 x 3 rotation of an xyzw quaternion."""
    return np.array(pybullet.getMatrixFromQuaternion(tuple(quaternion))).reshape(3, 3)


def link_hull_vertices(
    client: int, robot: int, link: int, frame: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """The vertices of ``link``'s collision mesh, as posed now, in ``frame`` (world position and
    rotation), and the mesh's faces."""
    shape = pybullet.getCollisionShapeData(robot, link, physicsClientId=client)[0]
    vertices, faces = read_obj(shape[4].decode())
    state = pybullet.getLinkState(robot, link, computeForwardKinematics=True, physicsClientId=client)
    # the collision frame is given in the link's inertial frame
    local = vertices * np.array(shape[3]) @ rotation(shape[6]).T + np.array(shape[5])
    world = local @ rotation(state[1]).T + np.array(state[0])
    position, rot = frame
    return (world - position) @ rot, faces


FK_MISMATCH = 1e-5  # m and rad: the most panda_py's forward kinematics may differ from pybullet's to be used
FK_EDGE = 1e-4  # an estimated error this near its tolerance is left to pybullet's forward kinematics
CALIBRATION_POSES = 32


@dataclass(frozen=True)
class GraspKinematics:
    """panda_py's closed-form forward kinematics, moved onto pybullet's grasp link: a candidate's
    grasp errors without posing the arm, within FK_MISMATCH of pybullet's (``calibrated``)."""

    offset: np.ndarray  # (4, 4): the grasp link in panda_py's end-effector frame

    @classmethod
    def calibrated(cls, client: int, robot: int, rng: np.random.Generator) -> GraspKinematics | None:
        """The offset read at one random pose and checked at CALIBRATION_POSES more (None where
        they disagree by more than FK_MISMATCH); the arm is left as it was."""
        posed = [s[0] for s in pybullet.getJointStates(robot, pw.PANDA_ARM_JOINTS, physicsClientId=client)]
        poses = rng.uniform(pw.PANDA_LOWER, pw.PANDA_UPPER, (CALIBRATION_POSES + 1, 7))
        grasps = [pybullet_grasp(client, robot, q) for q in poses]
        pw.pose_arm(client, robot, np.array(posed))
        kinematics = cls(np.linalg.inv(end_effector(poses[0])) @ grasps[0])
        for q, grasp in zip(poses[1:], grasps[1:]):
            if max(kinematics.errors(q, grasp)) > FK_MISMATCH:
                return None
        return kinematics

    def errors(self, q: np.ndarray, target: np.ndarray) -> tuple[float, float]:
        """(metres, radians) between the grasp link at joints ``q`` and the ``target`` pose (4 x 4),
        both in the robot's base link frame."""
        (a, b, c), (d, e, f) = (end_effector(q) @ self.offset)[:3].tolist(), target[:3].tolist()
        trace = a[0] * d[0] + a[1] * d[1] + a[2] * d[2] + b[0] * e[0] + b[1] * e[1] + b[2] * e[2]
        trace += c[0] * f[0] + c[1] * f[1] + c[2] * f[2]
        position = math.dist((a[3], b[3], c[3]), (d[3], e[3], f[3]))
        return position, math.acos(max(-1.0, min(1.0, (trace - 1) / 2)))


def unposed_acceptance(errors: tuple[float, float], position_tolerance: float, angle_tolerance: float) -> bool | None:
    """Whether pybullet's acceptance test passes a candidate of these ``GraspKinematics.errors``, or
    None where an error lies within FK_EDGE of its tolerance (pybullet's forward kinematics decides)."""
    position, angle = errors
    if abs(position - position_tolerance) <= FK_EDGE or abs(angle - angle_tolerance) <= FK_EDGE:
        return None
    return position <= position_tolerance and angle <= angle_tolerance


def end_effector(q: np.ndarray) -> np.ndarray:
    """panda_py's end-effector pose (4 x 4, the base link's frame) at joints ``q``."""
    return np.asarray(pw.analytic_ik_module().fk(q))


def pybullet_grasp(client: int, robot: int, q: np.ndarray) -> np.ndarray:
    """The grasp link's pose (4 x 4, the base link's frame) by pybullet's forward kinematics at ``q``."""
    pw.pose_arm(client, robot, q)
    state = pybullet.getLinkState(robot, pw.PANDA_GRASP_LINK, computeForwardKinematics=True, physicsClientId=client)
    position, orientation = pybullet.multiplyTransforms(*pw.inverse_base_link_pose(client, robot), state[4], state[5])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation(orientation), position
    return pose


def grasp_target(end_effector_target: np.ndarray) -> np.ndarray:
    """The grasp link's target (4 x 4) of panda_py's end-effector target (``analytic_ik_target``)."""
    target = end_effector_target.copy()
    target[:3, 3] += pw.PANDA_EE_TO_GRASP_LINK * target[:3, 2]
    return target


@dataclass(frozen=True)
class GraspVerdict:
    """The pre-test at one grasp position. ``depths[o]``: how far, beyond PRETEST_SLACK, some
    sphere reaches into a box when the grasp link is exactly at the target in orientation o;
    ``doomed``: the orientations where one does so by more than the acceptance bound."""

    depths: tuple[float, ...]
    doomed: tuple[int, ...]
    reach: float  # the largest distance of a sphere's centre from the grasp point
    kinematics: GraspKinematics | None = None

    def surely_collides(self, orientation: int, position_error: float, angle_error: float) -> bool:
        """A candidate in ``orientation`` whose grasp link forward kinematics puts ``position_error``
        and ``angle_error`` off the target certainly collides (its spheres moved at most this much)."""
        moved = position_error + 2 * math.sin(angle_error / 2) * self.reach
        return self.depths[orientation] > moved

    def unposed_errors(self, q: np.ndarray, orientation: int, target: np.ndarray) -> tuple[float, float] | None:
        """The grasp errors of joints ``q`` against the grasp ``target`` (4 x 4, the base link's
        frame) by ``kinematics``, if they prove that the candidate surely collides; else None."""
        if self.kinematics is None or not self.worth_asking(orientation):
            return None
        errors = self.kinematics.errors(q, target)
        return errors if self.surely_collides(orientation, errors[0] + FK_MISMATCH, errors[1] + FK_MISMATCH) else None

    def worth_asking(self, orientation: int) -> bool:
        """Some sphere reaches into a box at the exact target: ``surely_collides`` may say yes."""
        return self.depths[orientation] > 0


@dataclass(frozen=True)
class GraspPretest:
    """Spheres rigid with the grasp link, posed in each grasp orientation: ``centres[o]`` (s, 3)
    relative to the grasp point, their ``radii`` (s,) and how far the acceptance tolerances may
    move each (``bounds``, (s,))."""

    centres: np.ndarray  # (orientations, s, 3)
    radii: np.ndarray
    bounds: np.ndarray

    @classmethod
    def of(
        cls,
        client: int,
        robot: int,
        links: Sequence[int],
        grasp_link: int,
        orientations: Sequence[Sequence[float]],
        position_tolerance: float,
        angle_tolerance: float,
    ) -> GraspPretest:
        """The pre-test of ``links``' hulls as the robot holds them now relative to ``grasp_link``."""
        state = pybullet.getLinkState(robot, grasp_link, computeForwardKinematics=True, physicsClientId=client)
        frame = (np.array(state[4]), rotation(state[5]))
        centres, radii = [np.zeros((0, 3))], [np.zeros(0)]
        for link in links:
            vertices, faces = link_hull_vertices(client, robot, link, frame)
            planes = face_planes(vertices, faces)
            if planes is not None:
                c, r = inscribed_spheres(vertices, *planes)
                centres.append(c)
                radii.append(r)
        c, r = np.concatenate(centres), np.concatenate(radii)
        keep = r - PRETEST_SLACK >= MIN_RADIUS
        c, r = spread_out(c[keep], r[keep])
        bounds = position_tolerance + 2 * math.sin(angle_tolerance / 2) * np.linalg.norm(c, axis=1)
        return cls(np.stack([c @ rotation(q).T for q in orientations]), r, bounds)

    def verdict(
        self, position: np.ndarray, low: np.ndarray, high: np.ndarray, kinematics: GraspKinematics | None = None
    ) -> GraspVerdict:
        """The pre-test at the grasp ``position`` against the boxes (low and high corners (b, 3),
        BOX_ROUNDING inside pybullet's); only the boxes that meet the spheres' bounding box are
        looked at."""
        if not len(self.radii):
            return GraspVerdict((-math.inf,) * len(self.centres), (), 0.0, kinematics)
        low, high = low - position, high - position
        near = np.flatnonzero(((low < self.box[1]) & (high > self.box[0])).all(axis=1))
        if not len(near):
            return GraspVerdict((-math.inf,) * len(self.centres), (), self.reach, kinematics)
        low, high, c = low[near], high[near], self.centres[:, :, None, :]
        gap = np.maximum(low - c, 0.0) + np.maximum(c - high, 0.0)
        into = self.radii - np.sqrt(np.square(gap).sum(axis=-1).min(axis=-1)) - PRETEST_SLACK  # (o, s)
        doomed = np.flatnonzero((into > self.bounds).any(axis=1)).tolist()
        return GraspVerdict(tuple(into.max(axis=1).tolist()), tuple(doomed), self.reach, kinematics)

    @functools.cached_property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """The low and high corners of a box around every sphere in every orientation."""
        r = self.radii[None, :, None]
        return (self.centres - r).min(axis=(0, 1)), (self.centres + r).max(axis=(0, 1))

    @functools.cached_property
    def reach(self) -> float:
        """The largest distance of a sphere's centre from the grasp point."""
        return float(np.linalg.norm(self.centres[0], axis=1).max())


def shrunk_boxes(half_extents: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Low and high corners (b, 3) of axis-aligned boxes, BOX_ROUNDING inside on every side."""
    inner = np.maximum(np.asarray(half_extents, float) - BOX_ROUNDING, 0.0)
    return np.asarray(centres, float) - inner, np.asarray(centres, float) + inner
