"""The paper's stow domain: a Panda on a movable base stows 8 objects into three crowded bins.

Task (paper, "Stowing objects into crowded bins"): place 8 identical objects with a 0.07 m
square footprint into three 0.4 m (x) by 0.3 m (y) bins that already hold 10 obstacles with a
0.05 m square footprint, each at a random position in a random bin; omega = the obstacles'
(x, y). A state is the tuple of object placements (x, y) so far (the robot's base pose is not
part of it); an action is (object x, object y, base x, base y), so a plan has 8 x 4 = 32
continuous decision variables. As in bin packing only side grasps from the open fronts are
allowed, so early placements can block later ones; in addition the placement must be within
reach of the sampled base pose, the constraint a uniform sampler does not know.

Layout (world frame, metres; y points into the bins, z up, the Panda's link 0 at z = 0):

- Bins: placement regions x in [c - 0.2, c + 0.2], y in [0, 0.3] for centres c = -0.5, 0, 0.5
  (their union's bounding box is x in [-0.7, 0.7]). Each bin is one body: floor, back wall, two
  side walls and a cover, 2 cm thick, open at the front (y = 0). The side walls stand 3 cm
  outside the region, so neighbouring bins' walls meet in the 0.1 m gaps. Floor top at
  z = 0.40, cover underside at z = 0.65.
- Panda: yaw fixed at +90 degrees (the arm faces +y); link 0 at (base x, base y, 0) with
  base x in [-2.0, 2.0], base y in [-1.5, -0.3], i.e. at least 0.3 m in front of the bins.
- Objects and obstacles: 0.12 m tall. The grasp target (link ``panda_grasptarget``) sits at
  the object's centre, 6 cm above the floor, hand pointing +y, fingers closing along x, either
  way up; the fingers are opened to 0.035 m each. The held object is not modelled in the arm
  check (at its placement it fits in a bin and overlaps nothing by the cheaper checks).

A placement is feasible iff, checked cheapest first (each failure has its own reason):

1. ``outside_bin``: the object's footprint lies inside one bin's placement region;
2. ``overlap``: it overlaps no obstacle and no placed object (exact square overlap);
3. ``approach_blocked``: the strip the hand sweeps from the open front is clear of obstacles
   and placed objects: x within +-0.10 m of the grasp, y from the front edge to the palm's
   front face (4 cm behind the grasp). Everything is 0.12 m tall, so no z test is needed; the
   strip never reaches a neighbouring bin's region;
4. ``base_outside``: the base pose lies in the base region;
5. ``no_ik``: a side grasp from that base has an IK solution whose forward kinematics is
   within 3 mm and 0.1 rad of the target pose;
6. ``arm_collision``: that arm configuration touches neither a bin, an obstacle, a placed
   object, nor itself (``getClosestPoints`` at distance 0).

Checks 5 and 6 use an IK seed table keyed by the placement's offset from the base
(dx, dy): self-collision-free solutions on a 2.5 cm grid of offsets up to 1.15 m, built once
per process (~11 s) far from the bins by continuation from neighbouring cells. With the yaw
fixed, a solution depends only on this offset. A query tries the stored solutions of the four
surrounding grid points, nearest first (at most 12 seeds), and accepts the first that passes
the collision check. Offsets beyond the table's reach fail at once. How a seed becomes a
solution is ``ik`` (config ``domain.ik``): panda_py's closed form (the default) or one round of
pybullet's IK, as in bin packing. A conservative pre-test (``grasp_pretest``: spheres
inscribed in the hand and fingers against the scene's boxes) spares the pybullet queries whose
answer, a collision, it proves.

Crowding (``Crowding``; config ``domain.n_obstacles``, ``obstacle_size``, ``n_objects``,
``object_size``): the paper's 10 obstacles of 0.05 m and 8 objects of 0.07 m by default; the
numbers above are the paper's, the world makes bodies for whichever crowding a domain uses.

Instances: 10 obstacles, each in a bin drawn uniformly, at a uniform position with its
footprint inside the region and overlapping no earlier obstacle. The draw is repeated (from
the same generator ``np.random.default_rng(seed)``) until ``greedy_stow`` places all 8
objects, which proves the instance solvable: candidates on a 2 cm grid, back row first and
left to right across the bins, each tried from the few bases of ``GREEDY_BASE_OFFSETS``; the
first feasible (placement, base) is taken. Everything is deterministic from the seed. The
obstacles are stored sorted by x then y, so omega and the context are canonical.

Contexts (``context``, config ``domain.context``), what learned samplers condition on:

- ``omega`` (the paper's): the obstacles' (x, y), a (10, 2) matrix (rows for arch=conv), the
  same at every node of a search.
- ``state``: a (10 + 8, 3) = (18, 3) matrix of rows (x, y, kind): the 10 obstacles (kind -1,
  sorted as in omega), then one row per object in placement order (the state's order), kind
  1 once placed, all zero until then. Why: the conv stack reads rows of poses, so placed
  objects become more rows of the same matrix (arch=dense flattens it to 54 numbers); the
  kind column tells obstacles, placed objects and empty slots apart without relying on row
  positions, and (0, 0) is a real placement (the middle bin's centre line); placement order
  makes a child's context its parent's with row 10 + len(state) filled in. The obstacle
  rows keep rows 0-9, so their first two columns are the omega context exactly.

The uniform sampler (``UniformStowSampler``) reads only the obstacle rows of either context
(it ignores placed objects, as the paper's does), so a uniform search is the same under both.
It draws placements uniformly over the bins' usable area (config ``domain.uniform_placements=
bins``, the paper's), or over the bounding box of the three bins (``box``; docs/history.md).
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from gandi.core.declare import SAMPLER_FINGERPRINTS, Added, Identity, Range, Role, above, at_least, metadata
from gandi_tasks import pybullet_world as pw
from gandi_tasks import side_grasp
from gandi_tasks.base import BaseOrder, Transition
from gandi_tasks.figure import FigureInstance, Outline, SampleLayout, SampleView, Shape, Shelf, Squares
from gandi_tasks.grasp_pretest import GraspKinematics, GraspPretest, GraspVerdict, shrunk_boxes
from gandi_tasks.seed_table_cache import cached_seed_table
from gandi_tasks.side_grasp import (
    ANGLE_TOLERANCE,
    BODY_HEIGHT,
    COVER_CLEARANCE,
    DEFAULT_IK,
    FLOOR_HEIGHT,
    GRASP_ORIENTATION_TUPLES,
    PANDA_BASE_YAW,
    PARKED,
    POSITION_TOLERANCE,
    SEED_GRID_STEP,
    WALL_THICKNESS,
    ArmCheck,
    Cell,
    Seed,
    SeededOffsets,
    SeedTable,
    ShelfDomain,
    ShelfWorld,
    build_flood_seed_table,
    check_ik_method,
    checked_transitions,
    corridor_blocked,
    first_failures,
    grasp_position,  # noqa: F401 (re-exported: read as module attributes)
    offset_seeds,
    square_overlaps,
    with_placement,
)
from gandi_tasks.spec import CONTEXT, IK, MISSING, PENALTY, SAMPLER, DomainSpec, register

SEED_TABLE_SOURCES = (pw, side_grasp, sys.modules[__name__])  # what this domain's IK seed table is built by

BIN_CENTRES_X = (-0.5, 0.0, 0.5)
BIN_CENTRES = np.array(BIN_CENTRES_X)
BIN_HALF_WIDTH = 0.2
BIN_DEPTH = 0.3
REGION_LOW = np.array([-0.7, 0.0])  # bounding box of the three placement regions, (x, y)
REGION_HIGH = np.array([0.7, 0.3])
BASE_LOW = np.array([-2.0, -1.5])  # region of the Panda's link 0, (x, y)
BASE_HIGH = np.array([2.0, -0.3])
BASE_ORIENTATION = pw.plain(pw.yaw_quaternion(PANDA_BASE_YAW))  # of the Panda's link 0
WALL_MARGIN = 0.03  # side walls stand this far outside each placement region
N_OBJECTS = 8
OBJECT_SIZE = 0.07
N_OBSTACLES = 10
OBSTACLE_SIZE = 0.05
SEED_TABLE_REACH = 1.15  # largest |(dx, dy)| the table covers
SEED_TABLE_MIN_DY = 0.275  # bases stand >= 0.3 m in front of the nearest placement
SEED_TABLE_START_DY = 0.55  # the table grows from the offset straight ahead at this distance
SEED_START_RESTARTS = 300  # random restarts (up to SEEDS_PER_CELL solutions) at the start cell
SEED_RESTARTS = 4  # per cell, where continuation from its neighbours finds nothing
SEEDS_PER_CELL = 6
SEED_NEIGHBOURS = 9  # at most this many neighbouring solutions seed a cell
MAX_SEEDS_PER_CHECK = 12
VERDICT_CACHE_LIMIT = 4096  # grasp positions whose pre-test verdict a world keeps
PRETEST_LINKS = (pw.PANDA_HAND_LINK, *pw.PANDA_FINGER_JOINTS)  # rigid with the grasp link (fingers' link = joint index)
TABLE_BASE = (0.0, -5.0)  # where the base stands while the table is built, far from the bins
SAMPLER_BASE_TRIES = 50
# learned: uniform bases ranked by a model of the experience's base tries; learned_same_checks: only
# those the seed table admits, within the arm checks of the uniform search (UniformStowSampler)
BASE_PROPOSALS = ("uniform", "learned", "learned_same_checks")
BASE_CANDIDATES = 4  # a learned base proposal ranks this many uniform bases per try it may make
GREEDY_STEP = 0.02
GREEDY_BASE_OFFSETS = ((0.0, 0.60), (0.0, 0.70), (-0.15, 0.65), (0.15, 0.65))  # placement - base
MAX_INSTANCE_DRAWS = 100
CONTEXTS = ("omega", "state")  # what learned samplers condition on (see the module docstring)
PLACEMENT_SAMPLERS = ("bins", "box")  # where the uniform sampler draws placements (UniformStowSampler)
# how an action gives the base: absolute (x, y) (the paper's), or relative to the placement as
# (distance, bearing): base = placement + distance (cos bearing, sin bearing)
BASE_FRAMES = ("absolute", "relative")
# the relative frame's uniform sampler: uninformed (a placement, a uniform base in the relative box) or the
# paper's (a placement, then its base search), its actions mapped into the frame
RELATIVE_UNIFORMS = ("uninformed", "paper")
# the relative frame's box: the arm reaches the seed table's offsets, and the base stands in front (-y) of the bins
RELATIVE_LOW = np.array([-BASE_HIGH[1], -np.pi])
RELATIVE_HIGH = np.array([1.15, 0.0])
OBSTACLE_KIND, OBJECT_KIND = -1.0, 1.0  # a state context's third column; empty object rows hold 0

Placement = tuple[float, float]
State = tuple[Placement, ...]


@dataclass(frozen=True)
class Crowding:
    """How crowded the bins are: the obstacles standing in them and the objects to stow (square
    footprints, sides in metres). The default is the paper's; a ValueError's message starts
    with the bad field's name."""

    n_obstacles: int = N_OBSTACLES
    obstacle_size: float = OBSTACLE_SIZE
    n_objects: int = N_OBJECTS
    object_size: float = OBJECT_SIZE

    def __post_init__(self) -> None:
        if self.n_obstacles < 0:
            raise ValueError(f"n_obstacles: must be >= 0 (got {self.n_obstacles})")
        if self.n_objects < 1:
            raise ValueError(f"n_objects: must be >= 1 (got {self.n_objects})")
        if not 0 < self.obstacle_size < BIN_DEPTH:
            raise ValueError(f"obstacle_size: must lie in (0, {BIN_DEPTH}) m (got {self.obstacle_size})")
        if not 0 < self.object_size <= 2 * pw.PANDA_FINGER_MAX_OPENING:
            raise ValueError(
                f"object_size must lie in (0, {2 * pw.PANDA_FINGER_MAX_OPENING}] m (the gripper's "
                f"opening), got {self.object_size}"
            )
        area = 3 * 2 * BIN_HALF_WIDTH * BIN_DEPTH
        if self.n_obstacles * self.obstacle_size**2 > area / 3:
            raise ValueError(
                f"n_obstacles: {self.n_obstacles} obstacles of {self.obstacle_size} m cover over a "
                f"third of the bins; their draw would rarely finish"
            )


PAPER_CROWDING = Crowding()


@dataclass(frozen=True)
class StowInstance:
    seed: int
    obstacles: tuple[Placement, ...]  # (x, y) centres, sorted by x then y


def bin_of(xy: np.ndarray, size: float = OBJECT_SIZE) -> np.ndarray:
    """(k,) index of the bin whose placement region holds each footprint of side ``size``, or -1."""
    half = size / 2
    centres = BIN_CENTRES
    inside_x = np.abs(xy[:, None, 0] - centres[None, :]) <= BIN_HALF_WIDTH - half + 1e-9
    inside_y = (xy[:, 1] >= half - 1e-9) & (xy[:, 1] <= BIN_DEPTH - half + 1e-9)
    inside = inside_x & inside_y[:, None]
    return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)


def blockers(
    obstacles: np.ndarray, placed: np.ndarray, crowding: Crowding = PAPER_CROWDING
) -> tuple[np.ndarray, np.ndarray]:
    """Centres (m, 2) and half sizes (m,) of everything already standing in the bins."""
    obstacles, placed = obstacles.reshape(-1, 2), placed.reshape(-1, 2)
    centres = np.concatenate([obstacles, placed])
    halves = np.concatenate(
        [np.full(len(obstacles), crowding.obstacle_size / 2), np.full(len(placed), crowding.object_size / 2)]
    )
    return centres, halves


def base_inside(base_xy: np.ndarray) -> np.ndarray:
    """(k,) bools: the base poses lie in the base region."""
    return np.all((base_xy >= BASE_LOW - 1e-9) & (base_xy <= BASE_HIGH + 1e-9), axis=-1)


def numpy_rejection(
    actions: np.ndarray, obstacles: np.ndarray, placed: np.ndarray, crowding: Crowding = PAPER_CROWDING
) -> list[str | None]:
    """The reason each action (k, 4) fails the cheap checks, or None if it passes them all."""
    xy, size = actions[:, :2], crowding.object_size
    centres, halves = blockers(obstacles, placed, crowding)
    return first_failures(
        len(actions),
        (
            ("outside_bin", bin_of(xy, size) < 0),
            ("overlap", square_overlaps(xy, size / 2, centres, halves)),
            ("approach_blocked", corridor_blocked(xy, centres, halves)),
            ("base_outside", ~base_inside(actions[:, 2:])),
        ),
    )


def placements_free(xy: np.ndarray, obstacles: np.ndarray, crowding: Crowding = PAPER_CROWDING) -> np.ndarray:
    """(k,) bools: the placements (k, 2) pass the cheap checks against the obstacles alone, from a
    base inside the base region (``numpy_rejection`` with nothing placed, its reason None)."""
    size = crowding.object_size
    centres, halves = blockers(obstacles, np.zeros((0, 2)), crowding)
    overlap = square_overlaps(xy, size / 2, centres, halves)
    return (bin_of(xy, size) >= 0) & ~overlap & ~corridor_blocked(xy, centres, halves)


@dataclass
class StowWorld(ShelfWorld):
    """The pybullet scene for stowing, built once per process and re-posed per check.

    Only the bodies of ``scene_bodies`` are ever tested against the arm, so a pose moves just the
    bodies whose place changes and leaves the objects it does not use where they stand.
    """

    bin_bodies: list[int]
    obstacle_bodies: list[int] = field(default_factory=list)
    object_bodies: list[int] = field(default_factory=list)
    crowding: Crowding | None = None  # what the obstacle and object bodies are made for
    posed_scene: tuple[tuple[Placement, ...], State] | None = None
    scene_bodies: list[int] = field(default_factory=list)  # bins and the posed obstacles and objects
    _positions: dict[int, tuple[float, ...]] = field(default_factory=dict, init=False, repr=False)
    _seeded: tuple[SeedTable, SeededOffsets] | None = field(default=None, init=False, repr=False, compare=False)
    _base_offset: tuple[float, float, float] | None = field(default=None, init=False, repr=False, compare=False)
    _pretest: GraspPretest | None = field(default=None, init=False, repr=False, compare=False)
    _kinematics: GraspKinematics | None = field(default=None, init=False, repr=False, compare=False)
    _boxes: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros((0, 3)), np.zeros((0, 3))), init=False, repr=False)
    _verdicts: dict[tuple[float, ...], GraspVerdict] = field(default_factory=dict, init=False, repr=False)

    @classmethod
    def build(cls) -> StowWorld:
        client = pw.connect_direct()
        robot = pw.load_panda(client, (*TABLE_BASE, 0.0), PANDA_BASE_YAW)
        bins = [pw.create_compound_box(client, bin_parts(cx)) for cx in BIN_CENTRES_X]
        world = cls(client, robot, bins)
        world.use(PAPER_CROWDING)
        # the arm alone: the same for every crowding
        world.seed_table = cached_seed_table("stow", SEED_TABLE_SOURCES, lambda: build_seed_table(world))
        world.pose_scene((), ())  # as the build leaves it, also when the table came from the cache
        world.set_base(*TABLE_BASE)
        return world

    def use(self, crowding: Crowding) -> None:
        """Make the obstacle and object bodies (parked) and open the fingers for ``crowding``
        (a no-op when they are made for it already)."""
        if crowding == self.crowding:
            return
        for body in self.obstacle_bodies + self.object_bodies:
            pw.remove_body(self.client, body)
        c = crowding
        self.obstacle_bodies = [
            pw.create_box(self.client, (c.obstacle_size / 2, c.obstacle_size / 2, BODY_HEIGHT / 2), PARKED)
            for _ in range(c.n_obstacles)
        ]
        self.object_bodies = [
            pw.create_box(
                self.client, (c.object_size / 2, c.object_size / 2, BODY_HEIGHT / 2), PARKED, rgba=(0.2, 0.5, 0.8, 1.0)
            )
            for _ in range(c.n_objects)
        ]
        pw.set_joint_positions(self.client, self.robot, pw.PANDA_FINGER_JOINTS, [c.object_size / 2] * 2)
        self.crowding, self.posed_scene, self._positions, self._verdicts = crowding, None, {}, {}
        self._pretest = GraspPretest.of(
            self.client,
            self.robot,
            PRETEST_LINKS,
            pw.PANDA_GRASP_LINK,
            GRASP_ORIENTATION_TUPLES,
            POSITION_TOLERANCE,
            ANGLE_TOLERANCE,
        )
        self._kinematics = GraspKinematics.calibrated(self.client, self.robot, np.random.default_rng(0))

    def pose_scene(self, obstacles: tuple[Placement, ...], state: State) -> None:
        """Pose the obstacles and the placed objects (a no-op when they are posed already)."""
        if (obstacles, state) == self.posed_scene:
            return
        if len(obstacles) > len(self.obstacle_bodies) or len(state) > len(self.object_bodies):
            raise ValueError(
                f"scene has {len(obstacles)} obstacles and {len(state)} objects; "
                f"at most {len(self.obstacle_bodies)} and {len(self.object_bodies)} fit the world"
            )
        for bodies, centres in ((self.obstacle_bodies, obstacles), (self.object_bodies, state)):
            for body, centre in zip(bodies, centres):
                self._place(body, centre)
        self.posed_scene = (obstacles, state)
        self.scene_bodies = self.bin_bodies + self.obstacle_bodies[: len(obstacles)] + self.object_bodies[: len(state)]
        self._boxes = scene_boxes(obstacles, state, self.crowding or PAPER_CROWDING)
        self._verdicts = {}

    def _place(self, body: int, centre: Placement) -> None:
        """Stand ``body`` on the floor at ``centre`` (no pybullet call when it stands there)."""
        position = (*centre, FLOOR_HEIGHT + BODY_HEIGHT / 2)
        if self._positions.get(body) != position:
            pw.set_pose(self.client, body, position)
            self._positions[body] = position

    def seeded_offsets(self) -> SeededOffsets:
        """The seed table's seeded cells (``SeededOffsets``), made once per table."""
        if self._seeded is None or self._seeded[0] is not self.seed_table:
            self._seeded = (self.seed_table, SeededOffsets.of(self.seed_table))
        return self._seeded[1]

    def set_base(self, x: float, y: float) -> None:
        if self._base_offset is None:
            self._base_offset = pw.base_inertial_offset(self.client, self.robot)
        pw.set_base_link_pose(self.client, self.robot, (x, y, 0.0), BASE_ORIENTATION, self._base_offset)

    def grasp_verdict(self, position: np.ndarray) -> GraspVerdict | None:
        """The hand and fingers' collision pre-test (``grasp_pretest``) at a grasp at ``position``
        against the bins and the posed obstacles and objects, kept per position until the scene
        changes (a base search asks it about one placement from many bases)."""
        if self._pretest is None:
            return None
        key = tuple(position.tolist())
        verdict = self._verdicts.get(key)
        if verdict is None:
            if len(self._verdicts) >= VERDICT_CACHE_LIMIT:
                self._verdicts.clear()
            verdict = self._verdicts[key] = self._pretest.verdict(position, *self._boxes, self._kinematics)
        return verdict

    def arm_collides(self) -> bool:
        """True if the arm, as posed now, touches a bin, an obstacle, a placed object or itself."""
        return self.contacts.touches(self.scene_bodies)

    def self_collides(self) -> bool:
        """True if the arm, as posed now, touches itself."""
        return pw.self_collision(self.client, self.robot)


def bin_parts(centre_x: float) -> list[pw.BoxPart]:
    """(half_extents, centre) of one bin's floor, back wall, side walls and cover."""
    return pw.shelf_bin_parts(
        centre_x, BIN_HALF_WIDTH + WALL_MARGIN, BIN_DEPTH, WALL_THICKNESS, FLOOR_HEIGHT, COVER_CLEARANCE
    )


def scene_boxes(obstacles: tuple[Placement, ...], state: State, crowding: Crowding) -> tuple[np.ndarray, np.ndarray]:
    """Low and high corners (b, 3) of the bins' parts, the obstacles and the placed objects, as the
    pre-test takes them (``grasp_pretest.shrunk_boxes``)."""
    parts = [part for cx in BIN_CENTRES_X for part in bin_parts(cx)]
    for centres, size in ((obstacles, crowding.obstacle_size), (state, crowding.object_size)):
        half = (size / 2, size / 2, BODY_HEIGHT / 2)
        parts += [(half, (x, y, FLOOR_HEIGHT + BODY_HEIGHT / 2)) for x, y in centres]
    return shrunk_boxes(np.array([h for h, _ in parts]), np.array([c for _, c in parts]))


def table_cells() -> set[Cell]:
    """Grid offsets (i, j) = (dx, dy) / SEED_GRID_STEP the seed table covers."""
    reach = int(SEED_TABLE_REACH / SEED_GRID_STEP)
    j_min = int(np.floor(SEED_TABLE_MIN_DY / SEED_GRID_STEP))
    return {
        (i, j)
        for i in range(-reach, reach + 1)
        for j in range(j_min, reach + 1)
        if np.hypot(i, j) * SEED_GRID_STEP <= SEED_TABLE_REACH
    }


def table_point(cell: Cell) -> tuple[float, float]:
    """The placement whose offset from TABLE_BASE is the cell's."""
    return TABLE_BASE[0] + cell[0] * SEED_GRID_STEP, TABLE_BASE[1] + cell[1] * SEED_GRID_STEP


def build_seed_table(world: StowWorld) -> SeedTable:
    """Self-collision-free grasp solutions (joints, orientation index) per offset cell.

    The base stands at TABLE_BASE, far from every other body. Random restarts find solutions
    for a start cell straight ahead; the rest is filled breadth first by continuation from
    built neighbours, with a few random restarts where that finds nothing
    (``build_flood_seed_table``). Cells without a solution stay empty and stop the spread.
    """
    world.pose_scene((), ())
    world.set_base(*TABLE_BASE)
    start = (0, int(round(SEED_TABLE_START_DY / SEED_GRID_STEP)))
    return build_flood_seed_table(
        table_cells(),
        start,
        table_point,
        world.solve_grasp,
        world.self_collides,
        np.random.default_rng(0),
        start_restarts=SEED_START_RESTARTS,
        restarts=SEED_RESTARTS,
        per_cell=SEEDS_PER_CELL,
        max_neighbours=SEED_NEIGHBOURS,
    )


def table_seeds(world: StowWorld, dx: float, dy: float) -> list[Seed]:
    """Stored solutions of the four grid offsets around (dx, dy), nearest first, at most MAX_SEEDS_PER_CHECK."""
    return offset_seeds(world.seed_table, dx, dy, MAX_SEEDS_PER_CHECK)


def fast_arm_check(
    world: StowWorld, x: float, y: float, base_x: float, base_y: float, ik: str = DEFAULT_IK
) -> ArmCheck:
    """IK (``ik``, one of IK_METHODS) from the seed table plus the arm collision check; the
    scene must already be posed."""
    seeds = table_seeds(world, x - base_x, y - base_y)
    if not seeds:
        return ArmCheck("no_ik")
    world.set_base(base_x, base_y)
    return world.seeded_check(x, y, seeds, world.arm_collides, ik)


def stow_world(crowding: Crowding = PAPER_CROWDING) -> StowWorld:
    """This process's stow world (built on first use, ~11 s with its seed table), its bodies
    made for ``crowding``."""
    world = pw.cached_world("stow", StowWorld.build)
    world.use(crowding)
    return world


def draw_obstacles(rng: np.random.Generator, crowding: Crowding = PAPER_CROWDING) -> tuple[Placement, ...]:
    """``crowding.n_obstacles`` non-overlapping obstacle centres, each in a uniformly drawn bin,
    sorted by x then y."""
    size = crowding.obstacle_size
    half = size / 2
    centres: list[np.ndarray] = []
    while len(centres) < crowding.n_obstacles:
        cx = BIN_CENTRES_X[rng.integers(len(BIN_CENTRES_X))]
        candidate = rng.uniform((cx - BIN_HALF_WIDTH + half, half), (cx + BIN_HALF_WIDTH - half, BIN_DEPTH - half))
        if all(np.max(np.abs(candidate - other)) >= size for other in centres):
            centres.append(candidate)
    return tuple(sorted((float(x), float(y)) for x, y in centres))


def greedy_candidates(size: float = OBJECT_SIZE) -> np.ndarray:
    """(m, 2) placements of footprints of side ``size`` on a GREEDY_STEP grid in every bin, back
    row first, left to right."""
    half = size / 2
    offsets = np.arange(-BIN_HALF_WIDTH + half, BIN_HALF_WIDTH - half + 1e-9, GREEDY_STEP)
    xs = [cx + dx for cx in BIN_CENTRES_X for dx in offsets]
    ys = np.arange(BIN_DEPTH - half, half - 1e-9, -GREEDY_STEP)
    return np.array([(x, y) for y in ys for x in xs])


def greedy_stow(
    obstacles: tuple[Placement, ...], state: State = (), crowding: Crowding = PAPER_CROWDING, ik: str = DEFAULT_IK
) -> State | None:
    """Place the objects one by one, after those of ``state``, at the first candidate reachable
    from a greedy base.

    Placing an object only removes options, so the scan never revisits earlier candidates.
    Returns the full state, or None when fewer than ``crowding.n_objects`` objects fit this way.
    """
    domain = Stow(crowding=crowding, ik=ik)
    instance = StowInstance(-1, obstacles)
    candidates = greedy_candidates(crowding.object_size)
    offsets = np.array(GREEDY_BASE_OFFSETS)
    start = 0
    while len(state) < crowding.n_objects:
        for i in range(start, len(candidates)):
            actions = np.hstack([np.repeat(candidates[i][None], len(offsets), 0), candidates[i] - offsets])
            feasible = [t.state for t in domain.step_many(instance, state, actions) if t.feasible]
            if feasible:
                state, start = cast(State, feasible[0]), i + 1
                break
        else:
            return None
    return state


def context_obstacles(context: np.ndarray) -> np.ndarray:
    """(n_obstacles, 2) obstacle centres from a context of either kind (or a flat omega): a
    state context's obstacle rows are the ones of kind OBSTACLE_KIND."""
    c = np.asarray(context, float)
    if c.ndim == 2 and c.shape[1] == 3:
        return c[c[:, 2] == OBSTACLE_KIND, :2]
    return c.reshape(-1, 2)


def state_context(obstacles: tuple[Placement, ...], state: State, crowding: Crowding = PAPER_CROWDING) -> np.ndarray:
    """(n_obstacles + n_objects, 3) float32 rows (x, y, kind): the obstacles, then the placed
    objects in the state's order, then zero rows."""
    n_obs, n_obj = crowding.n_obstacles, crowding.n_objects
    if len(obstacles) != n_obs or len(state) > n_obj:
        raise ValueError(
            f"a stow state context holds {n_obs} obstacles and at most {n_obj} objects, "
            f"got {len(obstacles)} and {len(state)}"
        )
    rows = np.zeros((n_obs + n_obj, 3), dtype=np.float32)
    rows[:n_obs, :2] = np.asarray(obstacles, dtype=np.float32).reshape(-1, 2)
    rows[:n_obs, 2] = OBSTACLE_KIND
    if state:
        placed = slice(n_obs, n_obs + len(state))
        rows[placed, :2] = np.asarray(state, dtype=np.float32).reshape(-1, 2)
        rows[placed, 2] = OBJECT_KIND
    return rows


def peek_uniform(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, n: int) -> np.ndarray:
    """The next n draws of ``rng.uniform(low, high)``, (n, len(low)), leaving ``rng`` as it was.
    Drawn at once they are the draws one at a time would give, in order, so a search may look
    ahead and then draw only as many as it used."""
    state = rng.bit_generator.state
    draws = rng.uniform(low, high, (n, len(low)))
    rng.bit_generator.state = state
    return draws


def absolute_bases(actions: np.ndarray) -> np.ndarray:
    """Relative-frame actions (x, y, distance, bearing) as the paper's (x, y, base x, base y)."""
    actions = np.asarray(actions, float).reshape(-1, 4)
    distance, bearing = actions[:, 2], actions[:, 3]
    bases = actions[:, :2] + np.stack([distance * np.cos(bearing), distance * np.sin(bearing)], axis=1)
    return np.concatenate([actions[:, :2], bases], axis=1)


def relative_bases(actions: np.ndarray) -> np.ndarray:
    """The inverse of ``absolute_bases``."""
    actions = np.asarray(actions, float).reshape(-1, 4)
    offset = actions[:, 2:] - actions[:, :2]
    polar = np.stack([np.hypot(offset[:, 0], offset[:, 1]), np.arctan2(offset[:, 1], offset[:, 0])], axis=1)
    return np.concatenate([actions[:, :2], polar], axis=1)


@dataclass
class RelativeUniformStowSampler:
    """The uninformed sampler of the relative frame: a placement as the paper's sampler draws it,
    and a base uniform over the relative box (distance, bearing from the placement); no search."""

    placements: str = "bins"
    crowding: Crowding = PAPER_CROWDING

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        xy = uniform_placements(rng, k, self.placements, self.crowding.object_size)
        return np.concatenate([xy, rng.uniform(RELATIVE_LOW, RELATIVE_HIGH, (k, 2))], axis=1)


@dataclass
class PaperUniformInRelativeFrame:
    """The paper's uniform sampler (a placement, then a base search) with its actions given in
    the relative frame: the same draws, mapped by ``relative_bases``."""

    paper: UniformStowSampler

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return relative_bases(self.paper.sample(context, k, rng))


def uniform_placements(rng: np.random.Generator, k: int, where: str = "bins", size: float = OBJECT_SIZE) -> np.ndarray:
    """(k, 2) uniform object placements: ``bins`` (the paper's) uniformly over the bins' usable
    area (a bin drawn uniformly, the bins being equal, then a footprint of side ``size`` inside it), or ``box``
    uniformly over the bounding box of the three regions (gaps and wall margins included)."""
    if where == "box":
        return rng.uniform(REGION_LOW, REGION_HIGH, (k, 2))
    if where != "bins":
        raise ValueError(f"placement sampler must be one of {list(PLACEMENT_SAMPLERS)}, got {where!r}")
    centres = BIN_CENTRES[rng.integers(len(BIN_CENTRES_X), size=k)]
    offsets = rng.uniform(*placement_offsets(size), (k, 2))
    return offsets + np.stack([centres, np.zeros(k)], axis=1)


@functools.cache
def placement_offsets(size: float) -> tuple[np.ndarray, np.ndarray]:
    """The box of a footprint's centre (x, y) relative to its bin's centre line, low and high corners."""
    half = size / 2
    return np.array([-BIN_HALF_WIDTH + half, half]), np.array([BIN_HALF_WIDTH - half, BIN_DEPTH - half])


@dataclass
class UniformStowSampler:
    """The paper's uniform sampler: a uniform placement in a bin, then a uniform base that reaches it.

    For each action the placement is drawn by ``uniform_placements`` (``placements``: "bins",
    the paper's, or "box", over the bins' bounding box, whose placements often fall outside
    every bin; docs/history.md). Base poses are then drawn uniformly from the base
    region until one passes ``fast_arm_check`` against the bins and the context's obstacles
    (placed objects are ignored, also where a state context holds them), at most ``tries``
    times; when none does, the last base tried is returned and the planner rejects the action.
    Placements failing the numpy checks against the obstacles (overlapping or behind an
    obstacle, or outside every bin) are infeasible from any base: they get one uniform base
    without a search.

    ``base_order`` (a learned base proposal) reorders the search: it is handed the obstacles,
    the placement and ``tries`` x BASE_CANDIDATES uniform bases, and returns the ``tries`` it
    tries first, in order; the search is otherwise the same, with the same maximum tries. With
    ``same_checks``, it is handed only the candidates the seed table admits (any other try fails
    with no arm check), and the search makes at most as many arm checks as the uniform search of
    the first ``tries`` candidates would if none reached: the count of those the table admits.
    With ``recording``, every base tried is kept as a row (placement x, y, base x, y, reached)
    until ``take_tries``.
    """

    placements: str = "bins"
    crowding: Crowding = PAPER_CROWDING
    tries: int = SAMPLER_BASE_TRIES
    ik: str = DEFAULT_IK  # how its base search solves IK (IK_METHODS)
    exhausted: int = 0  # actions whose base search found no reaching base
    searched: int = 0  # actions whose placement passed the numpy checks and got a base search
    base_order: BaseOrder | None = None
    same_checks: bool = False  # base_order ranks the admitted bases within uniform's arm checks
    recording: bool = False
    _tries: list[tuple[float, float, float, float, bool]] = field(default_factory=list, init=False, repr=False)

    first_stage_dim = 2  # the placement (x, y): what first_stage draws, before any arm check

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.complete(context, self.first_stage(context, k, rng), rng)

    def first_stage(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        """(k, 2) uniform placements: the cheap half of an action (``gandi.learn.ratio.resampling`` scores these
        before any base is searched)."""
        return uniform_placements(rng, k, self.placements, self.crowding.object_size)

    def complete(self, context: np.ndarray, placements: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(k, 4) actions: each placement with a base from its base search (see the class docstring)."""
        obstacles = context_obstacles(context)
        world = stow_world(self.crowding)
        world.pose_scene(tuple(map(tuple, obstacles)), ())
        free = placements_free(placements, obstacles, self.crowding)
        actions = np.empty((len(placements), 4))
        for i, ((x, y), searched) in enumerate(zip(placements.tolist(), free.tolist())):
            base = self._reaching_base(world, obstacles, x, y, rng) if searched else rng.uniform(BASE_LOW, BASE_HIGH)
            actions[i] = (x, y, *base)
        return actions

    def _reaching_base(
        self, world: StowWorld, obstacles: np.ndarray, x: float, y: float, rng: np.random.Generator
    ) -> np.ndarray:
        self.searched += 1
        if self.base_order is None:
            bases = peek_uniform(rng, BASE_LOW, BASE_HIGH, self.tries)
        else:
            bases = self._ranked_bases(world, obstacles, x, y, rng)
        hit = self._first_reaching(world, x, y, bases)
        if self.base_order is None:  # draw what the tries used, one base each
            rng.uniform(BASE_LOW, BASE_HIGH, (len(bases) if hit is None else hit + 1, 2))
        if hit is None:
            self.exhausted += 1
            return bases[-1]
        return bases[hit]

    def _first_reaching(self, world: StowWorld, x: float, y: float, bases: np.ndarray) -> int | None:
        """The index of the first of ``bases`` (n, 2) whose ``fast_arm_check`` at (x, y) passes, or
        None; the bases are tried in order (and recorded when recording). Those the seed table
        does not admit fail without an arm check, as in ``fast_arm_check``, so only the rest are checked."""
        admitted = world.seeded_offsets().admits(x - bases[:, 0], y - bases[:, 1])
        hit = None
        for i in np.flatnonzero(admitted).tolist():
            if fast_arm_check(world, x, y, float(bases[i, 0]), float(bases[i, 1]), self.ik).reason is None:
                hit = i
                break
        if self.recording:
            tried = bases[: len(bases) if hit is None else hit + 1].tolist()
            self._tries.extend((x, y, bx, by, i == hit) for i, (bx, by) in enumerate(tried))
        return hit

    def _ranked_bases(
        self, world: StowWorld, obstacles: np.ndarray, x: float, y: float, rng: np.random.Generator
    ) -> np.ndarray:
        """The bases a learned proposal tries at placement (x, y), in order (see the class docstring)."""
        assert self.base_order is not None
        uniform = rng.uniform(BASE_LOW, BASE_HIGH, (self.tries * BASE_CANDIDATES, 2))
        if not self.same_checks:
            return self.base_order(obstacles, np.array([x, y]), uniform)[: self.tries]
        admitted = world.seeded_offsets().admits(x - uniform[:, 0], y - uniform[:, 1])
        budget = int(admitted[: self.tries].sum())
        if budget == 0:  # the uniform search would have made no arm check: its last try, which fails free
            return uniform[self.tries - 1 : self.tries]
        return self.base_order(obstacles, np.array([x, y]), uniform[admitted])[:budget]

    def take_tries(self) -> np.ndarray:
        """The bases tried since the last call, (n, 5) rows (placement x, y, base x, y, reached)."""
        rows, self._tries = np.array(self._tries, dtype=float).reshape(-1, 5), []
        return rows


class Stow(ShelfDomain):
    """The domain the planner and the learner see (see the module docstring for the rules)."""

    name = "stow"
    action_low = np.concatenate([REGION_LOW, BASE_LOW])
    action_high = np.concatenate([REGION_HIGH, BASE_HIGH])
    context_shape = (N_OBSTACLES, 2)  # the paper's; an instance has its own (its context and crowding)

    def __init__(
        self,
        context: str = "omega",
        uniform_placements: str = "bins",
        crowding: Crowding = PAPER_CROWDING,
        ik: str = DEFAULT_IK,
        base_proposal: str = "uniform",
        base_frame: str = "absolute",
        relative_uniform: str = "uninformed",
    ):
        """``context`` is one of CONTEXTS, ``uniform_placements`` one of PLACEMENT_SAMPLERS (the
        uniform sampler's), ``crowding`` the obstacles and objects, ``ik`` one of IK_METHODS
        (how the arm checks solve IK), ``base_proposal`` one of BASE_PROPOSALS (how a learned
        sampler's base search proposes bases; the uniform sampler's are uniform either way); a
        ValueError's message starts with the argument's name. ``base_frame`` (one of BASE_FRAMES)
        is how an action gives the base: in the relative frame, actions, learned samplers and
        the uniform sampler (``RelativeUniformStowSampler``) are (x, y, distance, bearing), and
        the checks map them to the absolute base first; ``relative_uniform`` (one of
        RELATIVE_UNIFORMS) is that frame's uniform sampler, for collection and the paired
        baseline alike."""
        check_ik_method(ik)
        if base_frame not in BASE_FRAMES:
            raise ValueError(f"base_frame: must be one of {list(BASE_FRAMES)} (got {base_frame!r})")
        if base_frame == "relative" and base_proposal != "uniform":
            raise ValueError(
                "base_proposal: orders the paper's base search, which the relative frame has none of "
                f"(got {base_proposal!r})"
            )
        if relative_uniform not in RELATIVE_UNIFORMS:
            raise ValueError(f"relative_uniform: must be one of {list(RELATIVE_UNIFORMS)} (got {relative_uniform!r})")
        if relative_uniform != "uninformed" and base_frame != "relative":
            raise ValueError(
                f"relative_uniform: chooses the relative frame's uniform sampler, and base_frame is {base_frame!r}"
            )
        self.base_frame, self.relative_uniform = base_frame, relative_uniform
        if base_frame == "relative":
            self.action_low = np.concatenate([REGION_LOW, RELATIVE_LOW])
            self.action_high = np.concatenate([REGION_HIGH, RELATIVE_HIGH])
        self.ik = ik
        if base_proposal not in BASE_PROPOSALS:
            raise ValueError(f"base_proposal: must be one of {list(BASE_PROPOSALS)} (got {base_proposal!r})")
        self.base_proposal = base_proposal
        if context not in CONTEXTS:
            raise ValueError(f"context: must be one of {list(CONTEXTS)} (got {context!r})")
        if uniform_placements not in PLACEMENT_SAMPLERS:
            raise ValueError(
                f"uniform_placements must be one of {list(PLACEMENT_SAMPLERS)}, got {uniform_placements!r}"
            )
        self.context_mode = context
        self.uniform_placements = uniform_placements
        self.crowding = crowding
        self.context_shape = (
            (crowding.n_obstacles + crowding.n_objects, 3) if context == "state" else (crowding.n_obstacles, 2)
        )

    def instance(self, seed: int) -> StowInstance:
        rng = np.random.default_rng(seed)
        for _ in range(MAX_INSTANCE_DRAWS):
            obstacles = draw_obstacles(rng, self.crowding)
            if greedy_stow(obstacles, (), self.crowding, self.ik) is not None:
                return StowInstance(seed, obstacles)
        raise RuntimeError(f"no solvable obstacle layout found in {MAX_INSTANCE_DRAWS} draws (seed {seed})")

    def initial_state(self, instance: StowInstance) -> State:
        return ()

    def is_goal(self, instance: StowInstance, state: State) -> bool:
        return len(state) == self.crowding.n_objects

    def absolute(self, actions: np.ndarray) -> np.ndarray:
        """``actions`` (n, 4) with the absolute base the checks take."""
        actions = np.asarray(actions, float).reshape(-1, 4)
        return absolute_bases(actions) if self.base_frame == "relative" else actions

    def cheap_refusals(self, instance: StowInstance, state: State, actions: np.ndarray) -> np.ndarray:
        obstacles = np.array(instance.obstacles, float).reshape(-1, 2)
        placed = np.array(state, float).reshape(-1, 2)
        reasons = numpy_rejection(self.absolute(actions), obstacles, placed, self.crowding)
        return side_grasp.refused(reasons)

    def step_many(self, instance: StowInstance, state: State, actions: np.ndarray) -> list[Transition]:
        actions = self.absolute(actions)
        if len(state) >= self.crowding.n_objects:
            raise ValueError(f"state already holds all {self.crowding.n_objects} objects; no action applies")
        obstacles = np.array(instance.obstacles, float).reshape(-1, 2)
        reasons = numpy_rejection(actions, obstacles, np.array(state, float).reshape(-1, 2), self.crowding)
        world = stow_world(self.crowding)

        def arm_reason(action: np.ndarray) -> str | None:
            world.pose_scene(instance.obstacles, state)
            x, y, base_x, base_y = map(float, action)
            return fast_arm_check(world, x, y, base_x, base_y, self.ik).reason

        return checked_transitions(actions, reasons, arm_reason, lambda action: with_placement(state, action))

    def heuristic(self, instance: StowInstance, state: State) -> float:
        return float(self.crowding.n_objects - len(state))

    def context(self, instance: StowInstance, state: State) -> np.ndarray:
        """The obstacles' (x, y), or with context="state" the (x, y, kind) rows (module docstring)."""
        if self.context_mode == "state":
            return state_context(instance.obstacles, state, self.crowding)
        return np.array(instance.obstacles, dtype=np.float32).reshape(self.context_shape)

    def omega(self, instance: StowInstance) -> np.ndarray:
        return np.array(instance.obstacles, dtype=float).ravel()  # float64: it rebuilds the instance exactly

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> StowInstance:
        """The inverse of ``omega`` (instances cached on disk are rebuilt this way)."""
        xy = np.asarray(omega, float).reshape(-1, 2)
        n = self.crowding.n_obstacles
        if xy.shape != (n, 2):
            raise ValueError(f"a stow omega holds {n} obstacle (x, y), got shape {np.shape(omega)}")
        return StowInstance(seed, tuple((float(x), float(y)) for x, y in xy))

    def complete(self, instance: StowInstance, state: State) -> State | None:
        """``greedy_stow`` from ``state``: a full state, or None (which does not prove a dead end)."""
        return greedy_stow(instance.obstacles, tuple(state), self.crowding, self.ik)

    def uniform_sampler(self) -> UniformStowSampler | RelativeUniformStowSampler | PaperUniformInRelativeFrame:
        paper = UniformStowSampler(self.uniform_placements, self.crowding, ik=self.ik)
        if self.base_frame == "absolute":
            return paper
        if self.relative_uniform == "paper":
            return PaperUniformInRelativeFrame(paper)
        return RelativeUniformStowSampler(self.uniform_placements, self.crowding)


# ---------------------------------------------------------------- the spec (gandi_tasks.spec)


def _crowding(absent: float, allowed: Range) -> dict[str, Any]:
    """A crowding key, added after the first stow runs, which had the paper's (PAPER_CROWDING)."""
    return metadata(Role.PROBLEM, Added(since="2026-12-15", absent=absent), range=allowed)


def _frame_key(absent: str) -> dict[str, Any]:
    """A key of the relative base frame, added after the first runs (only their run identity lacks it)."""
    return metadata(Role.SEARCH, Added("2026-12-24", absent, frozenset(Identity) - {Identity.RUN}))


@dataclass
class StowKeys:
    """The keys of conf/domain/stow.yaml."""

    context: str = field(default="omega", metadata=CONTEXT)
    n_obstacles: int = field(default=MISSING, metadata=_crowding(10, at_least(0)))
    obstacle_size: float = field(default=MISSING, metadata=_crowding(0.05, above(0)))
    n_objects: int = field(default=MISSING, metadata=_crowding(8, at_least(1)))
    object_size: float = field(default=MISSING, metadata=_crowding(0.07, above(0)))
    # entries interpolate n_obstacles and n_objects
    context_shapes: dict[str, list[Any]] = field(default=MISSING, metadata=SAMPLER)
    # box: the only placements before the key, in the bins' bounding box
    uniform_placements: str = field(default=MISSING, metadata=metadata(Role.PROBLEM, Added("2026-12-15", "box")))
    reconsider_penalty: float = field(default=MISSING, metadata=PENALTY)
    ik: str = field(default="analytic", metadata=IK)
    # how sir's staged base search proposes bases: uniform, or ranked by a model of the base tries
    base_proposal: str = field(
        default="uniform", metadata=metadata(Role.SAMPLER, Added("2026-12-22", "uniform", SAMPLER_FINGERPRINTS))
    )
    # how an action gives the base: absolute (x, y), the paper's, or relative to the placement (distance, bearing)
    base_frame: str = field(default="absolute", metadata=_frame_key("absolute"))
    # the relative frame's uniform sampler: uninformed (a uniform base in the frame's box) or paper (its base search)
    relative_uniform: str = field(default="uninformed", metadata=_frame_key("uninformed"))


def from_config(domain_cfg: Mapping[str, Any]) -> Stow:
    """The domain of conf/domain/stow.yaml; a key the mapping lacks takes the class's default."""
    crowding = {key: domain_cfg[key] for key in vars(PAPER_CROWDING) if key in domain_cfg}
    for key, value in crowding.items():
        kind = int if isinstance(getattr(PAPER_CROWDING, key), int) else (int, float)
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ValueError(f"{key}: must be {'an integer' if kind is int else 'a number'} (got {value!r})")
    keys = ("context", "uniform_placements", "ik", "base_proposal", "base_frame", "relative_uniform")
    return Stow(crowding=Crowding(**crowding), **{key: domain_cfg[key] for key in keys if key in domain_cfg})


def within_reach(actions: np.ndarray) -> np.ndarray:
    """(k,) bools: the base of each action (object x, y, base x, y) lies where the IK seed table
    covers the placement (offset at most SEED_TABLE_REACH, at least SEED_TABLE_MIN_DY ahead): a
    necessary condition for reaching it, geometry only (no IK, no collisions)."""
    offset = np.asarray(actions, float)[:, :2] - np.asarray(actions, float)[:, 2:4]
    return (np.hypot(offset[:, 0], offset[:, 1]) <= SEED_TABLE_REACH) & (offset[:, 1] >= SEED_TABLE_MIN_DY)


def bins_scene(obstacles: np.ndarray, obstacle_size: float) -> list[Shape]:
    """The three bins and the instance's obstacles ((n, 2) centres)."""
    shelves: list[Shape] = [
        Shelf(cx, BIN_HALF_WIDTH, BIN_DEPTH, WALL_MARGIN, WALL_THICKNESS, "placement regions" if i == 0 else None)
        for i, cx in enumerate(BIN_CENTRES_X)
    ]
    return [*shelves, Squares(obstacles, obstacle_size, "obstacle", "obstacles")]


def sample_layout(domain: Stow) -> SampleLayout:
    """Two rows: the object placements over the three bins, the base poses in front of them;
    actions of the relative base frame are drawn with their absolute base."""
    size = domain.crowding.obstacle_size

    def bins(instance: FigureInstance) -> list[Shape]:
        return bins_scene(context_obstacles(instance.context), size)  # either context starts with the obstacles

    def bases(instance: FigureInstance) -> list[Shape]:
        low, high = (float(BASE_LOW[0]), float(BASE_LOW[1])), (float(BASE_HIGH[0]), float(BASE_HIGH[1]))
        return [*bins(instance), Outline(low, high, "base region")]

    def reach(samples: np.ndarray) -> str:
        return f"{within_reach(samples).mean():.0%} of the bases within IK reach of their placement"

    pad = WALL_MARGIN + WALL_THICKNESS + 0.03
    placements = SampleView(
        "object placements",
        (0, 1),
        ("x [m]", "y [m]"),
        (
            (float(REGION_LOW[0] - pad), float(REGION_HIGH[0] + pad)),
            (-0.03, float(BIN_DEPTH + WALL_THICKNESS + 0.02)),
        ),
        bins,
        target_label="on-target placements",
    )
    base_poses = SampleView(
        "base poses",
        (2, 3),
        ("base x [m]", "base y [m]"),
        (
            (float(BASE_LOW[0] - 0.05), float(BASE_HIGH[0] + 0.05)),
            (float(BASE_LOW[1] - 0.05), float(BIN_DEPTH + 0.05)),
        ),
        bases,
        note=reach,
        target_label="on-target base poses",
    )
    drawn = absolute_bases if domain.base_frame == "relative" else None
    describe = lambda i: f"{len(context_obstacles(i.context))} obstacles"  # noqa: E731
    return SampleLayout((placements, base_poses), describe, drawn=drawn)


SPEC = register(DomainSpec("stow", from_config, presets={"stow": StowKeys}, layout=sample_layout))
