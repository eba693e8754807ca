"""The paper's bin packing domain: a fixed Panda packs n identical square objects into a shelf.

Task (paper, "Bin packing problem"): place 5, 6, 7 or 8 identical objects with a square
footprint of side ``size`` into a rectangular region of a shelf bin; omega = [n_obj, size]; a
state is the tuple of placements (x, y) so far; an action is the (x, y) of the next object's
centre on the bin floor. Only side grasps from the open front are allowed, so objects placed at
the front early block the back: the dead ends the learned sampler must avoid.

The region's size is a ``BinGeometry`` (``width`` along x, ``depth`` along y) and the object
sizes are per n_obj ranges, both from the domain config: by default (conf/domain/bin_packing.yaml)
0.55 m x 0.3 m with sizes in DEFAULT_SIZE_MIN .. DEFAULT_SIZE_MAX; the paper's 1 m x 0.3 m region
with sizes from 0.05 m is WIDE_GEOMETRY (``BinPacking.wide()``, conf/domain/bin_packing_wide.yaml).

Layout (world frame, metres; y points into the bin, z up):

- Bin: a shelf open at the front (y = 0): floor, back wall, two side walls and a top cover,
  all 2 cm thick. The placement region is x in [-width/2, width/2], y in [0, depth]; the side
  walls stand 5 cm outside it (inner width width + 0.1 m) so the 0.2 m wide hand reaches most
  of the region. Floor top at z = 0.40, cover underside at z = 0.65 (0.25 m clearance; 0.20 m
  makes the elbow hit it in the back rows).
- Panda: link 0 at (0, -0.30, 0), yaw +90 degrees, so the arm faces +y.
- Objects: square footprint of side ``size``, a fixed height of 0.12 m (the paper gives no
  height). The grasp target (link ``panda_grasptarget``) sits at the object's centre, 6 cm
  above the floor, hand pointing +y, fingers closing along x, either way up. A lower grasp
  (the centre of a 5 cm cube) puts the wrist into the floor in most back-row solutions.
- The Panda opens only 0.08 m and its palm is 4 cm behind the grasp point, so objects wider
  than 0.08 m cannot really be held: the held object is not modelled in the arm check (at
  its placement it fits in the bin and overlaps nothing by the cheaper checks). The fingers
  are opened to min(size / 2, 0.04) each and are checked against everything else.

A placement is feasible iff, checked cheapest first (each failure has its own reason):

1. ``outside_bin``: the footprint lies inside the placement region;
2. ``overlap``: it overlaps no placed object (exact square-footprint overlap);
3. ``approach_blocked``: the strip the hand sweeps from the open front is clear of placed
   objects: x within +-0.10 m of the grasp, y from the front edge to the palm's front face
   (4 cm behind the grasp). Every object has the same height, so the strip's +-3 cm in z
   always meets them and needs no test. The final hand pose is left to the arm check.
4. ``no_ik``: a side grasp has an IK solution whose forward kinematics is within 3 mm and
   0.1 rad of the target pose;
5. ``arm_collision``: that arm configuration touches neither the bin, nor a placed object,
   nor itself (``getClosestPoints`` at distance 0).

Checks 4 and 5 are fast because IK starts from an IK seed table: collision-free solutions
(against the empty bin) on a 2.5 cm grid of placements covering every centre an object of
MIN_SIZE can take, built once per process and geometry by continuation from neighbouring
cells. A query tries the stored solutions of the four surrounding grid points as seeds, in
order of distance, and accepts the first that passes both checks. How a seed becomes a
solution is ``ik`` (config ``domain.ik``, tasks/side_grasp.py): "analytic" (the default),
panda_py's closed-form IK at the seed's joint 7 and branch, then at other joint 7 values;
"pybullet", one round of pybullet's IK from each seed. The slow ``reference_arm_check`` (many
random restarts of pybullet's IK) measures how often this misses.

Instances: n_obj uniform in ``n_obj_choices``; size uniform in [size_min[n_obj],
size_max[n_obj]], redrawn (from the same generator) until the greedy back-to-front packing
``greedy_pack`` places all n objects, which proves the instance solvable. Everything is
deterministic from the seed. Defaults: sizes in [0.105, 0.12], [0.10, 0.11], [0.09, 0.10],
[0.08, 0.09] m for 5, 6, 7, 8 objects; the wide layout: [0.05, 0.11], [0.05, 0.10],
[0.05, 0.09], [0.05, 0.08] m.

Contexts (``context``, config ``domain.context``), what learned samplers condition on:

- ``omega`` (the paper's): [n_obj, size], shape (2,), the same at every node of a search, so
  one distribution must cover all n_obj placements.
- ``state``: omega, then one slot (x, y, placed) per object, in placement order (the state's
  order), for max(n_obj_choices) slots; unplaced slots are all zero. Shape
  (2 + 3 * max(n_obj_choices),) = (26,) by default. Why: a flat vector suits the dense arch
  this domain uses; the mask column, because (0, 0) is a real slot value (x = 0 is the bin's
  centre line); placement order, because then a child's context is its parent's with slot
  len(state) filled in, and slot i is always "the i-th object placed" (sorting slots by
  position would shift every later slot when an object lands in front of earlier ones).
  The uniform sampler ignores the context, so a uniform search is the same under both;
  only learned samplers see the difference.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gandi.core.declare import Role, above, at_least, metadata
from gandi_tasks import pybullet_world as pw
from gandi_tasks import side_grasp
from gandi_tasks.base import Transition
from gandi_tasks.figure import SampleLayout, SampleView, Shelf
from gandi_tasks.seed_table_cache import cached_seed_table
from gandi_tasks.side_grasp import (
    BODY_HEIGHT,
    COVER_CLEARANCE,
    DEFAULT_IK,
    FLOOR_HEIGHT,
    PANDA_BASE_YAW,
    PARKED,
    REFERENCE_RESTARTS,
    SEED_GRID_STEP,
    WALL_THICKNESS,
    ArmCheck,
    Seed,
    SeedTable,
    ShelfDomain,
    ShelfWorld,
    build_grid_seed_table,
    centre_axes,
    check_ik_method,
    checked_transitions,
    corridor_blocked,
    first_failures,
    grasp_position,  # noqa: F401 (re-exported: read as module attributes)
    grid_seeds,
    square_overlaps,
    with_placement,
)
from gandi_tasks.spec import CONTEXT, IK, MISSING, PENALTY, SAMPLER, DomainSpec, register

SEED_TABLE_SOURCES = (pw, side_grasp, sys.modules[__name__])  # what this domain's IK seed table is built by

WALL_MARGIN = 0.05  # side walls stand this far outside the placement region
PANDA_BASE_POSITION = (0.0, -0.30, 0.0)
N_OBJ_CHOICES = (5, 6, 7, 8)
MIN_SIZE = 0.05  # the smallest object side allowed: the seed table covers every centre it can take
DEFAULT_SIZE_MIN = {5: 0.105, 6: 0.10, 7: 0.09, 8: 0.08}
DEFAULT_SIZE_MAX = {5: 0.12, 6: 0.11, 7: 0.10, 8: 0.09}
WIDE_SIZE_MIN = dict.fromkeys(N_OBJ_CHOICES, MIN_SIZE)
WIDE_SIZE_MAX = {5: 0.11, 6: 0.10, 7: 0.09, 8: 0.08}
PACKING_STEP = 0.01  # grid of candidate centres for greedy packing
MAX_OBJECTS = 40  # a bound on placements per state
CONTEXTS = ("omega", "state")  # what learned samplers condition on (see the module docstring)
SLOT_WIDTH = 3  # a state context's columns per object slot: x, y, placed

Placement = tuple[float, float]
State = tuple[Placement, ...]


@dataclass(frozen=True)
class BinGeometry:
    """The placement region on the bin floor: x in [-width/2, width/2], y in [0, depth] (metres)."""

    width: float
    depth: float

    def __post_init__(self) -> None:
        for name, value in (("width", self.width), ("depth", self.depth)):
            if not value > 0:
                raise ValueError(f"{name}: must be > 0 (metres) (got {value})")

    @property
    def region_low(self) -> np.ndarray:
        return np.array([-self.width / 2, 0.0])

    @property
    def region_high(self) -> np.ndarray:
        return np.array([self.width / 2, self.depth])

    @property
    def world_key(self) -> str:
        """The key of this geometry's world in ``pybullet_world.cached_world``."""
        return f"bin_packing:{self.width:.4f}x{self.depth:.4f}"


DEFAULT_GEOMETRY = BinGeometry(0.55, 0.3)
WIDE_GEOMETRY = BinGeometry(1.0, 0.3)  # the paper's region


@dataclass(frozen=True)
class BinPackingInstance:
    seed: int
    n_obj: int
    size: float


def inside_region(xy: np.ndarray, size: float, geometry: BinGeometry) -> np.ndarray:
    """(k,) bools: the square footprints centred at xy (k, 2) lie inside the placement region."""
    half = size / 2
    return np.all((xy - half >= geometry.region_low - 1e-9) & (xy + half <= geometry.region_high + 1e-9), axis=-1)


def numpy_rejection(xy: np.ndarray, placed: np.ndarray, size: float, geometry: BinGeometry) -> list[str | None]:
    """The reason each candidate fails the cheap checks, or None if it passes them all."""
    halves = np.full(len(placed), size / 2)
    return first_failures(
        len(xy),
        (
            ("outside_bin", ~inside_region(xy, size, geometry)),
            ("overlap", square_overlaps(xy, size / 2, placed, halves)),
            ("approach_blocked", corridor_blocked(xy, placed, halves)),
        ),
    )


@dataclass
class BinWorld(ShelfWorld):
    """The pybullet scene of one bin geometry, built once per process and re-posed per check."""

    bin_body: int
    geometry: BinGeometry
    object_bodies: list[int] = field(default_factory=list)
    object_size: float | None = None
    posed_state: State | None = None

    @classmethod
    def build(cls, geometry: BinGeometry) -> BinWorld:
        client = pw.connect_direct()
        robot = pw.load_panda(client, PANDA_BASE_POSITION, PANDA_BASE_YAW)
        world = cls(client, robot, pw.create_compound_box(client, bin_parts(geometry)), geometry)
        world.seed_table = cached_seed_table(
            f"bin_packing-{geometry.world_key}", SEED_TABLE_SOURCES, lambda: build_seed_table(world)
        )
        world.set_objects((), MIN_SIZE)  # as the build leaves it, also when the table came from the cache
        return world

    def set_objects(self, state: State, size: float) -> None:
        """Pose one body per placed object, creating bodies as needed (anew when the size changes)."""
        if size != self.object_size:
            for body in self.object_bodies:
                pw.remove_body(self.client, body)
            self.object_bodies, self.object_size, self.posed_state = [], size, None
        if state == self.posed_state:
            return
        if len(state) > MAX_OBJECTS:
            raise ValueError(f"state has {len(state)} placements, more than MAX_OBJECTS={MAX_OBJECTS}")
        half = (size / 2, size / 2, BODY_HEIGHT / 2)
        while len(self.object_bodies) < len(state):
            self.object_bodies.append(pw.create_box(self.client, half, PARKED))
        for i, body in enumerate(self.object_bodies):
            if i < len(state):
                x, y = state[i]
                pw.set_pose(self.client, body, (x, y, FLOOR_HEIGHT + BODY_HEIGHT / 2))
            else:
                pw.set_pose(self.client, body, PARKED)
        self.posed_state = state
        pw.set_joint_positions(
            self.client, self.robot, pw.PANDA_FINGER_JOINTS, [min(size / 2, pw.PANDA_FINGER_MAX_OPENING)] * 2
        )

    def arm_collides(self, n_placed: int) -> bool:
        """True if the arm, as posed now, touches the bin, one of the placed objects or itself."""
        return self.touches([self.bin_body, *self.object_bodies[:n_placed]])


def bin_parts(geometry: BinGeometry) -> list[pw.BoxPart]:
    """(half_extents, centre) of the floor, back wall, side walls and cover."""
    return pw.shelf_bin_parts(
        0.0, geometry.width / 2 + WALL_MARGIN, geometry.depth, WALL_THICKNESS, FLOOR_HEIGHT, COVER_CLEARANCE
    )


def seed_grid_axes(geometry: BinGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Grid of placement centres the seed table covers (every centre a MIN_SIZE object can take)."""
    return centre_axes(geometry.region_low, geometry.region_high, MIN_SIZE / 2, SEED_GRID_STEP)


def build_seed_table(world: BinWorld) -> SeedTable:
    """The world's IK seed table (``build_grid_seed_table``) against the empty bin."""
    world.set_objects((), MIN_SIZE)
    return build_grid_seed_table(
        *seed_grid_axes(world.geometry), world.solve_grasp, lambda: world.arm_collides(0), np.random.default_rng(0)
    )


def table_seeds(world: BinWorld, x: float, y: float) -> list[Seed]:
    """Stored solutions of the four grid points around (x, y), nearest first."""
    return grid_seeds(world.seed_table, *seed_grid_axes(world.geometry), x, y)


def fast_arm_check(world: BinWorld, x: float, y: float, n_placed: int, ik: str = DEFAULT_IK) -> ArmCheck:
    """IK (``ik``, one of IK_METHODS) from the seed table plus the arm collision check; objects
    must already be posed."""
    return world.seeded_check(x, y, table_seeds(world, x, y), lambda: world.arm_collides(n_placed), ik)


def reference_arm_check(
    world: BinWorld,
    x: float,
    y: float,
    n_placed: int,
    rng: np.random.Generator,
    restarts: int = REFERENCE_RESTARTS,
    ik: str = DEFAULT_IK,
) -> ArmCheck:
    """Slow check for benchmarking: the fast check (``ik``), then many random restarts of
    pybullet's IK in both orientations."""
    return world.reference_check(
        x, y, fast_arm_check(world, x, y, n_placed, ik), lambda: world.arm_collides(n_placed), rng, restarts
    )


def bin_world(geometry: BinGeometry) -> BinWorld:
    """This process's world for ``geometry`` (built on first use, a few seconds with its seed table)."""
    return pw.cached_world(geometry.world_key, lambda: BinWorld.build(geometry))


# Candidate orders of greedy packing: back rows first (each row from one side), or columns
# from one side (each column from the back).
PACKING_ORDERS = (
    "back_rows_left_to_right",
    "back_rows_right_to_left",
    "columns_left_to_right",
    "columns_right_to_left",
)


def packing_candidates(geometry: BinGeometry, size: float, order: str, step: float = PACKING_STEP) -> np.ndarray:
    """(k, 2) centres on a ``step`` grid that keep an object of side ``size`` in the region, in ``order``."""
    if order not in PACKING_ORDERS:
        raise ValueError(f"order: must be one of {PACKING_ORDERS} (got {order!r})")
    half = size / 2
    low, high = geometry.region_low, geometry.region_high
    if order.endswith("left_to_right"):
        xs = np.arange(low[0] + half, high[0] - half + 1e-9, step)
    else:
        xs = np.arange(high[0] - half, low[0] + half - 1e-9, -step)
    ys = np.arange(high[1] - half, low[1] + half - 1e-9, -step)  # back to front
    grid = np.stack(np.meshgrid(xs, ys), axis=-1)  # (len(ys), len(xs), 2): rows
    if order.startswith("columns"):
        grid = grid.transpose(1, 0, 2)
    return grid.reshape(-1, 2)


def first_feasible(
    world: BinWorld, state: State, size: float, candidates: np.ndarray, ik: str = DEFAULT_IK
) -> int | None:
    """The index of the first candidate feasible from ``state``, or None: the numpy pre-checks
    on all candidates at once, then the arm check on those that pass, in order."""
    placed = np.array(state, float).reshape(-1, 2)
    reasons = numpy_rejection(candidates, placed, size, world.geometry)
    world.set_objects(state, size)
    for i in [i for i, reason in enumerate(reasons) if reason is None]:
        x, y = candidates[i]
        if fast_arm_check(world, float(x), float(y), len(state), ik).reason is None:
            return i
    return None


def pack_greedily(
    world: BinWorld, n_obj: int, size: float, candidates: np.ndarray, state: State, ik: str = DEFAULT_IK
) -> State | None:
    """Add objects to ``state`` until it holds ``n_obj``, each at the first feasible candidate
    after the previous one's (the earlier ones stay infeasible: more objects only block more).
    None when the candidates run out first."""
    start = 0
    while len(state) < n_obj:
        i = first_feasible(world, state, size, candidates[start:], ik)
        if i is None:
            return None
        x, y = candidates[start + i]
        state, start = state + ((float(x), float(y)),), start + i + 1
    return state


def greedy_pack(
    geometry: BinGeometry, n_obj: int, size: float, step: float = PACKING_STEP, ik: str = DEFAULT_IK
) -> State | None:
    """Place n_obj objects back row first, left to right, each at the first feasible candidate.

    Returns the full state, or None when fewer than ``n_obj`` objects fit this way.
    """
    candidates = packing_candidates(geometry, size, PACKING_ORDERS[0], step)
    return pack_greedily(bin_world(geometry), n_obj, size, candidates, (), ik)


def check_sizes(
    geometry: BinGeometry, n_obj_choices: Sequence[int], size_min: Mapping[int, float], size_max: Mapping[int, float]
) -> None:
    """ValueError unless every n in n_obj_choices lies in [1, MAX_OBJECTS] and has sizes with
    MIN_SIZE <= size_min[n] <= size_max[n] <= the region's smaller side."""
    if len(n_obj_choices) == 0:
        raise ValueError("n_obj_choices: must not be empty (got [])")
    largest = min(geometry.width, geometry.depth)
    for n in n_obj_choices:
        if not 1 <= n <= MAX_OBJECTS:
            raise ValueError(f"n_obj_choices: must lie in [1, {MAX_OBJECTS}] (got {n})")
        for name, sizes in (("size_min", size_min), ("size_max", size_max)):
            if n not in sizes:
                raise ValueError(f"{name}: has no entry for n_obj={n}")
        low, high = size_min[n], size_max[n]
        if not MIN_SIZE <= low:
            raise ValueError(
                f"size_min: must be >= {MIN_SIZE} (the seed table's smallest object) (got {low} for n_obj={n})"
            )
        if not low <= high:
            raise ValueError(f"size_max: must be >= size_min ({low}) for n_obj={n} (got {high})")
        if not high <= largest:
            raise ValueError(
                f"size_max: must fit the region (<= {largest}, its smaller side) (got {high} for n_obj={n})"
            )


def check_context(context: object) -> None:
    """ValueError unless ``context`` is one of CONTEXTS (the message starts with the key)."""
    if context not in CONTEXTS:
        raise ValueError(f"context: must be one of {list(CONTEXTS)} (got {context!r})")


def placement_slots(state: State, n_slots: int) -> np.ndarray:
    """(n_slots, 3) float32: (x, y, 1) per placement in the state's order, then zero rows."""
    if len(state) > n_slots:
        raise ValueError(f"state has {len(state)} placements, more than the context's {n_slots} slots")
    slots = np.zeros((n_slots, SLOT_WIDTH), dtype=np.float32)
    if state:
        slots[: len(state), :2] = np.asarray(state, dtype=np.float32).reshape(-1, 2)
        slots[: len(state), 2] = 1.0
    return slots


class BinPacking(ShelfDomain):
    """The domain the planner and the learner see (see the module docstring for the rules)."""

    name = "bin_packing"
    context_shape = (2,)  # context="omega"; an instance with context="state" has its own

    def __init__(
        self,
        geometry: BinGeometry = DEFAULT_GEOMETRY,
        n_obj_choices: Sequence[int] = N_OBJ_CHOICES,
        size_min: Mapping[int, float] = DEFAULT_SIZE_MIN,
        size_max: Mapping[int, float] = DEFAULT_SIZE_MAX,
        context: str = "omega",
        ik: str = DEFAULT_IK,
    ):
        """n-object instances have sizes in [size_min[n], size_max[n]]; ``context`` is one of
        CONTEXTS, ``ik`` one of IK_METHODS (how the arm checks solve IK). A ValueError's
        message starts with the name of the bad argument (the domain config key of the same name)."""
        check_sizes(geometry, n_obj_choices, size_min, size_max)
        check_context(context)
        check_ik_method(ik)
        self.ik = ik
        self.geometry = geometry
        self.action_low = geometry.region_low
        self.action_high = geometry.region_high
        self.n_obj_choices = tuple(int(n) for n in n_obj_choices)
        self.size_min = {n: float(size_min[n]) for n in self.n_obj_choices}
        self.size_max = {n: float(size_max[n]) for n in self.n_obj_choices}
        self.context_mode = context
        self.max_objects = max(self.n_obj_choices)  # slots of a state context
        if context == "state":
            self.context_shape = (2 + SLOT_WIDTH * self.max_objects,)

    @classmethod
    def wide(cls, context: str = "omega", ik: str = DEFAULT_IK) -> BinPacking:
        """The paper's 1 m x 0.3 m region and sizes from 0.05 m (conf/domain/bin_packing_wide.yaml)."""
        return cls(WIDE_GEOMETRY, N_OBJ_CHOICES, WIDE_SIZE_MIN, WIDE_SIZE_MAX, context, ik)

    def instance(self, seed: int) -> BinPackingInstance:
        rng = np.random.default_rng(seed)
        n_obj = int(rng.choice(self.n_obj_choices))
        for _ in range(100):
            size = float(rng.uniform(self.size_min[n_obj], self.size_max[n_obj]))
            if greedy_pack(self.geometry, n_obj, size, ik=self.ik) is not None:
                return BinPackingInstance(seed, n_obj, size)
        raise RuntimeError(f"no solvable size found for n_obj={n_obj} in 100 draws (seed {seed})")

    def initial_state(self, instance: BinPackingInstance) -> State:
        return ()

    def is_goal(self, instance: BinPackingInstance, state: State) -> bool:
        return len(state) == instance.n_obj

    def step_many(self, instance: BinPackingInstance, state: State, actions: np.ndarray) -> list[Transition]:
        actions = np.asarray(actions, float).reshape(-1, 2)
        if len(state) >= instance.n_obj:
            raise ValueError(f"state already holds all {instance.n_obj} objects; no action applies")
        placed = np.array(state, float).reshape(-1, 2)
        reasons = numpy_rejection(actions, placed, instance.size, self.geometry)
        world = bin_world(self.geometry)

        def arm_reason(action: np.ndarray) -> str | None:
            world.set_objects(state, instance.size)
            return fast_arm_check(world, float(action[0]), float(action[1]), len(state), self.ik).reason

        return checked_transitions(actions, reasons, arm_reason, lambda action: with_placement(state, action))

    def cheap_refusals(self, instance: BinPackingInstance, state: State, actions: np.ndarray) -> np.ndarray:
        placed = np.array(state, float).reshape(-1, 2)
        reasons = numpy_rejection(np.asarray(actions, float).reshape(-1, 2), placed, instance.size, self.geometry)
        return side_grasp.refused(reasons)

    def complete(self, instance: BinPackingInstance, state: State) -> State | None:
        """A full state reached from ``state`` by greedy packing on a 1 cm grid, trying each of
        PACKING_ORDERS in turn, or None if none completes it. A sufficient test that ``state``
        is solvable, not a necessary one: None does not prove a dead end."""
        world = bin_world(self.geometry)
        for order in PACKING_ORDERS:
            candidates = packing_candidates(self.geometry, instance.size, order)
            full = pack_greedily(world, instance.n_obj, instance.size, candidates, tuple(state), self.ik)
            if full is not None:
                return full
        return None

    def heuristic(self, instance: BinPackingInstance, state: State) -> float:
        return float(instance.n_obj - len(state))

    def context(self, instance: BinPackingInstance, state: State) -> np.ndarray:
        """omega, or with context="state" omega and the placement slots (module docstring)."""
        omega = self.omega(instance).astype(np.float32)
        if self.context_mode == "omega":
            return omega
        return np.concatenate([omega, placement_slots(state, self.max_objects).ravel()])

    def omega(self, instance: BinPackingInstance) -> np.ndarray:
        return np.array([instance.n_obj, instance.size], dtype=float)  # float64: it rebuilds the instance exactly

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> BinPackingInstance:
        """The inverse of ``omega`` (instances cached on disk are rebuilt this way)."""
        if np.shape(omega) != (2,):
            raise ValueError(f"a bin packing omega is [n_obj, size], got shape {np.shape(omega)}")
        return BinPackingInstance(seed, int(omega[0]), float(omega[1]))


# ---------------------------------------------------------------- the spec (gandi_tasks.spec)


@dataclass
class BinPackingWideKeys:
    """The keys of conf/domain/bin_packing_wide.yaml, the paper's 1 m layout (calibrated before
    the backtracking search existed, so without the penalty key)."""

    width: float = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=above(0)))
    depth: float = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=above(0)))
    n_obj_choices: list[int] = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=at_least(1)))
    size_min: list[float] = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=above(0)))
    size_max: list[float] = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=above(0)))
    context: str = field(default="omega", metadata=CONTEXT)
    context_shapes: dict[str, list[int]] = field(default=MISSING, metadata=SAMPLER)
    # how the arm checks solve IK: analytic (panda_py's closed form) or pybullet
    ik: str = field(default="analytic", metadata=IK)


@dataclass
class BinPackingKeys(BinPackingWideKeys):
    """The keys of conf/domain/bin_packing.yaml."""

    reconsider_penalty: float = field(default=MISSING, metadata=PENALTY)
    # model=gandi's generator family in this domain (the preset's finding); read only as model.family's
    # default, which identities hold
    gandi_family: str = field(default=MISSING, metadata=metadata(Role.BOOKKEEPING))


def from_config(domain_cfg: Mapping[str, Any]) -> BinPacking:
    """The domain of a bin packing preset; a key the mapping lacks takes the class's default."""
    n_obj = list(domain_cfg["n_obj_choices"])
    sizes: dict[str, dict[int, float]] = {}
    for key in ("size_min", "size_max"):
        values = list(domain_cfg[key])
        if len(values) != len(n_obj):
            raise ValueError(f"{key}: needs one entry per domain.n_obj_choices ({len(n_obj)}) (got {len(values)})")
        sizes[key] = {int(n): float(v) for n, v in zip(n_obj, values)}
    geometry = BinGeometry(float(domain_cfg["width"]), float(domain_cfg["depth"]))
    given = {key: domain_cfg[key] for key in ("context", "ik") if key in domain_cfg}
    return BinPacking(geometry, n_obj, sizes["size_min"], sizes["size_max"], **given)


def sample_layout(domain: BinPacking) -> SampleLayout:
    """The placements over the domain's bin; the episode shown has the report's n_obj objects
    (omega = [n_obj, size])."""
    geometry = domain.geometry
    shelf = Shelf(0.0, geometry.width / 2, geometry.depth, WALL_MARGIN, WALL_THICKNESS, label="placement region")
    low, high = geometry.region_low, geometry.region_high
    pad = WALL_MARGIN + WALL_THICKNESS + 0.01
    limits = ((float(low[0] - pad), float(high[0] + pad)), (-0.02, float(high[1] + WALL_THICKNESS + 0.01)))
    view = SampleView(
        "placements",
        (0, 1),
        ("x [m]", "y [m]"),
        limits,
        lambda instance: [shelf],
        target_label="on-target placements (episodes with this omega)",
    )
    return SampleLayout(
        (view,),
        lambda i: f"omega = [n_obj {i.omega[0]:.0f}, size {i.omega[1]:.3f}]",
        prefer_episode=lambda omega, n_obj: int(round(float(omega[0]))) == n_obj,
    )


SPEC = register(
    DomainSpec(
        "bin_packing",
        from_config,
        presets={"bin_packing": BinPackingKeys, "bin_packing_wide": BinPackingWideKeys},
        layout=sample_layout,
    )
)
