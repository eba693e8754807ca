"""The paper's reconfiguration domain: a fixed Panda clears movable obstacles to reach a target.

Task (paper, "Reconfiguration planning in a tight space"): one shelf-like bin of 0.7 m (x) by
0.4 m (y) holds five movable obstacles with a 0.05 m square footprint at random positions and
a target object with a 0.07 m footprint along the back. The robot must reach the target: the
goal is any state in which the arm has a collision-free side grasp of it. An action moves one
obstacle: (which obstacle, its new x, its new y), so the action has one discrete and two
continuous values; the planner's action vector is ``[choice, x, y]`` with the choice a float
holding an int in 0..4, and the learned samplers generate only (x, y) (``action_low`` and
``action_high`` bound the placement). There are no dead ends, only no-progress moves; the
planner is breadth-first with no fixed depth. omega = the obstacles' initial (x, y) and the
target's (x, y); a state is the tuple of the obstacles' current (x, y), in obstacle order.

Layout (world frame, metres; y points into the bin, z up, the Panda's link 0 at z = 0):

- Bin: placement region x in [-0.35, 0.35], y in [0, 0.4]; one body of floor, back wall, two
  side walls and a cover, 2 cm thick, open at the front (y = 0). The side walls stand 8 cm
  outside the region so the 0.2 m wide hand reaches the outer columns. Floor top at z = 0.40,
  cover underside at z = 0.65.
- Panda: link 0 at (-0.35, -0.40, 0), yaw +90 degrees (the arm faces +y): in front of the
  bin's left edge. Measured with the empty bin (``benchmarks/reconfiguration_checks.py``),
  87% of the bin has a collision-free side grasp by the fast check below (91% by a slow
  check with 100 random restarts). Two regions have none: the back-left corner (x < -0.22,
  y > 0.25), where IK solutions exist but the arm hits the bin (the paper's empty top-left
  corner), and the back-right corner (x > 0.15 at the back wall, x > 0.3 at y = 0.25), out
  of reach. 62% of the back edge is reachable, so targets lie in x ~ [-0.225, 0.165].
- Obstacles and target: 0.12 m tall. The target's centre is at y = 0.365 (against the back
  wall), x uniform along the back edge. Grasps (link ``panda_grasptarget``) sit at an
  object's centre, 6 cm above the floor, hand pointing +y, fingers closing along x, either way
  up; the fingers are opened to 0.035 m each. A held or grasped object is left out of the arm
  check (its fingertips touch it by construction).

Goal (``is_goal``): the approach corridor of the target (x within +-0.10 m of its centre, y
from the open front to the palm's front face 4 cm in front of the grasp point, as in stow) is
clear of obstacles, and one of the target's stored arm configurations touches no obstacle.
The target never moves, so its configurations are computed once per target (per process):
up to ``MAX_TARGET_CONFIGS`` distinct IK solutions, collision-free against the empty bin and
the arm itself, from the seed table and random restarts. The goal test is then numpy (the
corridor, then the obstacles' boxes against the stored configurations' link AABBs) and at
most a few ``getClosestPoints`` calls, cached by state.

A move of obstacle i to (x, y) is feasible iff, checked cheapest first (reasons in order):

1. ``pick_approach_blocked``: the corridor to obstacle i where it stands is blocked by
   another obstacle or the target;
2. ``outside_bin``: the footprint at (x, y) leaves the placement region;
3. ``overlap``: it overlaps another obstacle or the target (obstacle i has been lifted);
4. ``approach_blocked``: the corridor to (x, y) is blocked by another obstacle or the target;
5. ``pick_no_ik`` / ``pick_arm_collision``: no side grasp of obstacle i where it stands has a
   collision-free IK solution (against the bin, the other obstacles, the target, itself);
   cached per (state, obstacle), so a node pays for each obstacle once;
6. ``no_ik`` / ``arm_collision``: the same at the placement, with obstacle i lifted.

IK uses a seed table, as bin packing does: collision-free solutions against the empty bin on
the 2.5 cm grid of obstacle centres, built once per process (~5 s); a query tries the stored
solutions of the four surrounding grid points (at most 12 seeds), solved by ``ik`` (config
``domain.ik``: panda_py's closed form, the default, or one round of pybullet's IK each).

Heuristic: the number of blocking obstacles, minimised over the stored target configurations:
those in the target's corridor plus those touching that configuration. It is 0 exactly at a
goal and is a lower bound on the moves left (each blocker must be moved at least once), so a
move that lowers it makes progress. What it misses: moves that are needed but do not change
the count (clearing the corridor to a blocker so that it can be picked, or making room for
it) look like no-progress moves, as does moving a blocker to another blocking pose; and an
obstacle that would block some other IK solution of the target than the stored ones is not seen.

Instances (``instance(seed)``, everything from ``np.random.default_rng(seed)``): the target x is
drawn uniformly along the back edge until the target has a stored configuration (it is reachable
in the empty bin); then five obstacles are drawn uniformly with their footprints in the bin,
overlapping neither each other nor the target, and the draw (of the target and the obstacles) is
repeated until (a) at least ``min_blockers`` obstacles block the target (default 2: the initial
state is no goal and every plan has at least two moves) and (b) ``greedy_reconfigure`` clears
the target, which proves the instance solvable: hill climbing on (blockers, blockers that cannot
be picked), moving blockers first, each to the first feasible improving place on a 5 cm grid
(far from the target's corridor first). The obstacles keep their draw order (the action's choice
indexes it).
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from gandi.core.declare import Range, Role, at_least, metadata
from gandi_tasks import pybullet_world as pw
from gandi_tasks import side_grasp
from gandi_tasks.base import Transition
from gandi_tasks.figure import Cells, FigureInstance, Moves, SampleLayout, SampleView, Shape, Shelf, Squares
from gandi_tasks.quiet_pybullet import pybullet
from gandi_tasks.seed_table_cache import cached_seed_table
from gandi_tasks.side_grasp import (  # noqa: F401 (re-exported: read as module attributes)
    ARM_CHECKS,
    BODY_HEIGHT,
    COVER_CLEARANCE,
    DEFAULT_IK,
    FLOOR_HEIGHT,
    GRASP_ORIENTATIONS,
    PANDA_BASE_YAW,
    PARKED,
    REFERENCE_RESTARTS,
    SEED_GRID_STEP,
    WALL_THICKNESS,
    ArmCheck,
    Seed,
    ShelfDomain,
    ShelfWorld,
    add_distinct,
    build_grid_seed_table,
    centre_axes,
    check_ik_method,
    checked_transitions,
    corridor_blocked,
    corridor_hits,
    first_failures,
    grasp_position,
    grid_seeds,
    random_joints,
    square_overlaps,
)
from gandi_tasks.spec import IK, MISSING, DomainSpec, register

SEED_TABLE_SOURCES = (pw, side_grasp, sys.modules[__name__])  # what this domain's IK seed table is built by

REGION_LOW = np.array([-0.35, 0.0])  # the bin's placement region, (x, y)
REGION_HIGH = np.array([0.35, 0.4])
WALL_MARGIN = 0.08  # side walls stand this far outside the placement region
PANDA_BASE_POSITION = (-0.35, -0.40, 0.0)
N_OBSTACLES = 5
OBSTACLE_SIZE = 0.05
TARGET_SIZE = 0.07
TARGET_Y = float(REGION_HIGH[1] - TARGET_SIZE / 2)  # the target stands against the back wall
FINGER_OPENING = TARGET_SIZE / 2  # per finger
MAX_TARGET_CONFIGS = 4
TARGET_RESTARTS = 30
MIN_BLOCKERS = 2  # every instance needs at least two moves (the heuristic is a lower bound)
GREEDY_STEP = 0.05
MAX_GREEDY_MOVES = 3 * N_OBSTACLES
MAX_INSTANCE_DRAWS = 200
CACHE_LIMIT = 200_000  # entries per cache before it is cleared

Placement = tuple[float, float]
State = tuple[Placement, ...]
TargetConfig = tuple[np.ndarray, int, np.ndarray]  # joints, orientation index, link AABBs (L, 2, 3)


@dataclass(frozen=True)
class ReconfigurationInstance:
    seed: int
    obstacles: tuple[Placement, ...]  # initial (x, y) centres, in obstacle (choice) order
    target: Placement


@dataclass(frozen=True)
class Blocking:
    """Which obstacles keep the arm from the target: in its corridor, or touching each stored configuration."""

    corridor: np.ndarray  # (N_OBSTACLES,) bools
    touching: np.ndarray  # (n_configs, N_OBSTACLES) bools; obstacles in the corridor are not tested

    @property
    def reachable(self) -> bool:
        """The target has a stored configuration at all (it is reachable in the empty bin)."""
        return len(self.touching) > 0

    @property
    def blockers(self) -> np.ndarray:
        """(N_OBSTACLES,) bools: the blocking set of the configuration with the fewest blockers."""
        if not self.reachable:
            return np.ones(N_OBSTACLES, bool)
        per_config = self.corridor[None, :] | self.touching
        return per_config[int(np.argmin(per_config.sum(axis=1)))]

    @property
    def count(self) -> int:
        """Blocking obstacles (N_OBSTACLES + 1 when the target cannot be reached at all)."""
        return int(self.blockers.sum()) if self.reachable else N_OBSTACLES + 1


def as_state(state: Sequence[Sequence[float]] | np.ndarray) -> State:
    """The canonical hashable state: a tuple of (x, y) float pairs."""
    return tuple((float(x), float(y)) for x, y in state)


def footprint_inside(xy: np.ndarray, half: float) -> np.ndarray:
    """(k,) bools: the square footprints of half side ``half`` centred at xy (k, 2) lie in the region."""
    return np.all((xy - half >= REGION_LOW - 1e-9) & (xy + half <= REGION_HIGH + 1e-9), axis=-1)


def scene_squares(state: State, target: Placement) -> tuple[np.ndarray, np.ndarray]:
    """Centres (N_OBSTACLES + 1, 2) and half sides of the obstacles, then the target."""
    centres = np.array(list(state) + [target], float).reshape(-1, 2)
    halves = np.array([OBSTACLE_SIZE / 2] * len(state) + [TARGET_SIZE / 2])
    return centres, halves


def numpy_rejection(state: State, target: Placement, choices: np.ndarray, xy: np.ndarray) -> list[str | None]:
    """The reason each move (obstacle ``choices[i]`` to ``xy[i]``) fails the cheap checks, or None."""
    centres, halves = scene_squares(state, target)
    active = np.ones((len(choices), len(centres)), bool)
    active[np.arange(len(choices)), choices] = False  # the moved obstacle is lifted
    half = OBSTACLE_SIZE / 2
    return first_failures(
        len(choices),
        (
            ("pick_approach_blocked", corridor_blocked(centres[choices], centres, halves, active)),
            ("outside_bin", ~footprint_inside(xy, half)),
            ("overlap", square_overlaps(xy, half, centres, halves, active)),
            ("approach_blocked", corridor_blocked(xy, centres, halves, active)),
        ),
    )


def in_corridor_of(xy: Placement, centres: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """(m,) bools: which of the squares (centres (m, 2), half sides (m,)) meet the corridor to a grasp at xy."""
    return corridor_hits(np.array([xy], float), centres, halves)[0]


def target_corridor(state: State, target: Placement) -> np.ndarray:
    """(N_OBSTACLES,) bools: the obstacles in the target's approach corridor."""
    centres = np.array(state, float).reshape(-1, 2)
    return in_corridor_of(target, centres, np.full(len(centres), OBSTACLE_SIZE / 2))


def pick_corridor_blocked(state: State, target: Placement, i: int) -> bool:
    """The corridor to obstacle i where it stands meets another obstacle or the target."""
    centres, halves = scene_squares(state, target)
    others = np.arange(len(centres)) != i
    return bool(in_corridor_of(state[i], centres[others], halves[others]).any())


def boxes_meet_aabbs(state: State, aabbs: np.ndarray) -> np.ndarray:
    """(N_OBSTACLES,) bools: the obstacle's box meets one of the link AABBs (L, 2, 3)."""
    centres = np.array(state, float).reshape(-1, 2)
    half = OBSTACLE_SIZE / 2
    low = np.column_stack([centres - half, np.full(len(centres), FLOOR_HEIGHT)])
    high = np.column_stack([centres + half, np.full(len(centres), FLOOR_HEIGHT + BODY_HEIGHT)])
    meet = np.all((low[:, None, :] <= aabbs[None, :, 1, :]) & (high[:, None, :] >= aabbs[None, :, 0, :]), axis=-1)
    return meet.any(axis=1)


def seed_grid_axes() -> tuple[np.ndarray, np.ndarray]:
    """Grid of the obstacle centres the seed table covers (the target's centre lies within it)."""
    return centre_axes(REGION_LOW, REGION_HIGH, OBSTACLE_SIZE / 2, SEED_GRID_STEP)


@dataclass
class ReconfigurationWorld(ShelfWorld):
    """The pybullet scene, built once per process and re-posed per check, with the caches."""

    bin_body: int
    obstacle_bodies: list[int]
    target_body: int
    posed: tuple[State, Placement | None] | None = None
    target_configs: dict[Placement, list[TargetConfig]] = field(default_factory=dict)
    blocking_cache: dict[tuple[Placement, State], Blocking] = field(default_factory=dict)
    pick_cache: dict[tuple[Placement, State, int, str], str | None] = field(default_factory=dict)

    @classmethod
    def build(cls) -> ReconfigurationWorld:
        client = pw.connect_direct()
        robot = pw.load_panda(client, PANDA_BASE_POSITION, PANDA_BASE_YAW)
        pw.set_joint_positions(client, robot, pw.PANDA_FINGER_JOINTS, [FINGER_OPENING] * 2)
        obstacles = [
            pw.create_box(
                client, (OBSTACLE_SIZE / 2, OBSTACLE_SIZE / 2, BODY_HEIGHT / 2), PARKED, rgba=(0.3, 0.7, 0.3, 1.0)
            )
            for _ in range(N_OBSTACLES)
        ]
        target = pw.create_box(
            client, (TARGET_SIZE / 2, TARGET_SIZE / 2, BODY_HEIGHT / 2), PARKED, rgba=(0.9, 0.5, 0.1, 1.0)
        )
        world = cls(client, robot, pw.create_compound_box(client, bin_parts()), obstacles, target)
        world.pose_scene((), None)
        world.seed_table = cached_seed_table(
            "reconfiguration",
            SEED_TABLE_SOURCES,
            lambda: build_grid_seed_table(
                *seed_grid_axes(), world.solve_grasp, world.arm_collides, np.random.default_rng(0)
            ),
        )
        return world

    def pose_scene(self, state: State, target: Placement | None) -> None:
        """Pose the obstacles (``state``; fewer park the rest) and the target (None parks it)."""
        if (state, target) == self.posed:
            return
        if len(state) > N_OBSTACLES:
            raise ValueError(f"state has {len(state)} obstacles; the world holds {N_OBSTACLES}")
        z = FLOOR_HEIGHT + BODY_HEIGHT / 2
        for i, body in enumerate(self.obstacle_bodies):
            pw.set_pose(self.client, body, (*state[i], z) if i < len(state) else PARKED)
        pw.set_pose(self.client, self.target_body, (*target, z) if target is not None else PARKED)
        self.posed = (state, target)

    def arm_collides(self, skip: int | None = None) -> bool:
        """True if the arm, as posed now, touches the bin, an obstacle other than ``skip``, the
        target or itself (parked bodies are far away and never touch)."""
        return self.touches(
            [self.bin_body, self.target_body] + [b for i, b in enumerate(self.obstacle_bodies) if i != skip]
        )

    def link_aabbs(self) -> np.ndarray:
        """(L, 2, 3) world AABBs of the arm's links as posed now (base link included)."""
        n = pybullet.getNumJoints(self.robot, physicsClientId=self.client)
        return np.array([pybullet.getAABB(self.robot, link, physicsClientId=self.client) for link in range(-1, n)])

    def clear_caches_if_full(self) -> None:
        for cache in (self.blocking_cache, self.pick_cache, self.target_configs):
            if len(cache) > CACHE_LIMIT:
                cache.clear()


def bin_parts() -> list[pw.BoxPart]:
    """(half_extents, centre) of the floor, back wall, side walls and cover."""
    return pw.shelf_bin_parts(
        0.0, REGION_HIGH[0] + WALL_MARGIN, REGION_HIGH[1], WALL_THICKNESS, FLOOR_HEIGHT, COVER_CLEARANCE
    )


def reconfiguration_world() -> ReconfigurationWorld:
    """This process's reconfiguration world (built on first use, ~5 s with its seed table)."""
    return pw.cached_world("reconfiguration", ReconfigurationWorld.build)


def table_seeds(world: ReconfigurationWorld, x: float, y: float) -> list[Seed]:
    """Stored solutions of the four grid points around (x, y), nearest first."""
    return grid_seeds(world.seed_table, *seed_grid_axes(), x, y)


def fast_arm_check(world: ReconfigurationWorld, x: float, y: float, skip: int | None, ik: str = DEFAULT_IK) -> ArmCheck:
    """IK (``ik``, one of IK_METHODS) from the seed table plus the arm collision check
    (obstacle ``skip`` left out); the scene must already be posed."""
    return world.seeded_check(x, y, table_seeds(world, x, y), lambda: world.arm_collides(skip), ik)


def reference_arm_check(
    world: ReconfigurationWorld,
    x: float,
    y: float,
    skip: int | None,
    rng: np.random.Generator,
    restarts: int = REFERENCE_RESTARTS,
    ik: str = DEFAULT_IK,
) -> ArmCheck:
    """Slow check for benchmarks and tests: the fast check (``ik``), then many random restarts
    of pybullet's IK in both orientations."""
    return world.reference_check(
        x, y, fast_arm_check(world, x, y, skip, ik), lambda: world.arm_collides(skip), rng, restarts
    )


def target_configs(world: ReconfigurationWorld, target: Placement) -> list[TargetConfig]:
    """Up to MAX_TARGET_CONFIGS distinct side-grasp solutions for the target, collision-free
    against the empty bin and the arm itself, with their link AABBs (cached per target).

    Table seeds first (three rounds each), then TARGET_RESTARTS random restarts from a
    generator with a fixed seed, so the result depends on the target alone.
    """
    if target in world.target_configs:
        return world.target_configs[target]
    x, y = target
    world.pose_scene((), None)
    rng = np.random.default_rng(0)
    tries = table_seeds(world, x, y) + [(random_joints(rng), a % 2) for a in range(TARGET_RESTARTS)]
    solutions: list[Seed] = []
    found: list[TargetConfig] = []
    for seed, orientation in tries:
        if len(found) >= MAX_TARGET_CONFIGS:
            break
        if add_distinct(solutions, world.solve_grasp(x, y, seed, orientation, 3), orientation, world.arm_collides):
            found.append((*solutions[-1], world.link_aabbs()))
    world.clear_caches_if_full()
    world.target_configs[target] = found
    return found


def blocking(world: ReconfigurationWorld, state: State, target: Placement) -> Blocking:
    """Which obstacles block the target in ``state`` (cached by state): the corridor in numpy,
    then, per stored configuration, ``getClosestPoints`` only for obstacles outside the
    corridor whose box meets one of the configuration's link AABBs."""
    key = (target, state)
    if key in world.blocking_cache:
        return world.blocking_cache[key]
    configs = target_configs(world, target)
    in_corridor = target_corridor(state, target)
    touching = np.zeros((len(configs), len(state)), bool)
    for c, (joints, _, aabbs) in enumerate(configs):
        candidates = np.flatnonzero(boxes_meet_aabbs(state, aabbs) & ~in_corridor)
        if len(candidates) == 0:
            continue
        world.pose_scene(state, target)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, joints)
        for j in candidates:
            touching[c, j] = pw.pairwise_collision(world.client, world.robot, world.obstacle_bodies[j])
    result = Blocking(in_corridor, touching)
    world.clear_caches_if_full()
    world.blocking_cache[key] = result
    return result


def pick_reason(
    world: ReconfigurationWorld, state: State, target: Placement, i: int, ik: str = DEFAULT_IK
) -> str | None:
    """Why obstacle i cannot be grasped where it stands by the arm check (``ik``): "pick_no_ik",
    "pick_arm_collision", or None; cached per (state, obstacle, ik). The corridor is not tested here."""
    key = (target, state, i, ik)
    if key not in world.pick_cache:
        world.pose_scene(state, target)
        reason = fast_arm_check(world, *state[i], skip=i, ik=ik).reason
        world.clear_caches_if_full()
        world.pick_cache[key] = None if reason is None else f"pick_{reason}"
    else:  # counted as the check it stands for: a search's count must not depend on earlier searches
        ARM_CHECKS.value += 1
    return world.pick_cache[key]


def draw_target(rng: np.random.Generator) -> Placement:
    """A target centre along the back edge, x uniform."""
    half = TARGET_SIZE / 2
    return float(rng.uniform(REGION_LOW[0] + half, REGION_HIGH[0] - half)), TARGET_Y


def draw_obstacles(rng: np.random.Generator, target: Placement) -> tuple[Placement, ...]:
    """N_OBSTACLES uniform centres with footprints in the bin, overlapping neither each other nor the target."""
    half = OBSTACLE_SIZE / 2
    centres: list[Placement] = []
    while len(centres) < N_OBSTACLES:
        x, y = rng.uniform(REGION_LOW + half, REGION_HIGH - half)
        squares, halves = scene_squares(tuple(centres), target)
        if not square_overlaps(np.array([[x, y]]), half, squares, halves)[0]:
            centres.append((float(x), float(y)))
    return tuple(centres)


def greedy_candidates(target: Placement) -> np.ndarray:
    """(m, 2) placements on a GREEDY_STEP grid, farthest from the target's x first, back row first."""
    half = OBSTACLE_SIZE / 2
    xs = np.arange(REGION_LOW[0] + half, REGION_HIGH[0] - half + 1e-9, GREEDY_STEP)
    ys = np.arange(REGION_HIGH[1] - half, REGION_LOW[1] + half - 1e-9, -GREEDY_STEP)
    grid = np.array([(x, y) for x in xs for y in ys])
    order = np.lexsort((-grid[:, 1], -np.round(np.abs(grid[:, 0] - target[0]), 6)))
    return grid[order]


class Reconfiguration(ShelfDomain):
    """The domain the planner and the learner see (see the module docstring for the rules)."""

    name = "reconfiguration"
    action_low = REGION_LOW.copy()  # the continuous part of the action: the placement (x, y)
    action_high = REGION_HIGH.copy()
    n_choices = N_OBSTACLES  # the discrete part: which obstacle moves (action[0])
    context_shape = (N_OBSTACLES + 1, 2)

    def __init__(self, min_blockers: int = MIN_BLOCKERS, ik: str = DEFAULT_IK):
        """Instances need at least ``min_blockers`` obstacles blocking the target at the start;
        ``ik`` is one of IK_METHODS (how the arm checks solve IK; the target's stored
        configurations are pybullet's either way)."""
        if not 1 <= min_blockers <= N_OBSTACLES:
            raise ValueError(f"min_blockers: must lie in [1, {N_OBSTACLES}] (got {min_blockers})")
        check_ik_method(ik)
        self.min_blockers = int(min_blockers)
        self.ik = ik

    def instance(self, seed: int) -> ReconfigurationInstance:
        rng = np.random.default_rng(seed)
        world = reconfiguration_world()
        for _ in range(MAX_INSTANCE_DRAWS):
            target = draw_target(rng)
            if not target_configs(world, target):
                continue
            instance = ReconfigurationInstance(seed, draw_obstacles(rng, target), target)
            if self.heuristic(instance, instance.obstacles) >= self.min_blockers and greedy_reconfigure(self, instance):
                return instance
        raise RuntimeError(f"no solvable instance found in {MAX_INSTANCE_DRAWS} draws (seed {seed})")

    def instance_from_omega(self, seed: int, omega: np.ndarray) -> ReconfigurationInstance:
        """The inverse of ``omega`` (instances cached on disk are rebuilt this way)."""
        xy = np.asarray(omega, float).reshape(-1, 2)
        if xy.shape != (N_OBSTACLES + 1, 2):
            raise ValueError(
                f"a reconfiguration omega holds {N_OBSTACLES} obstacle (x, y) and the target's, "
                f"got shape {np.shape(omega)}"
            )
        return ReconfigurationInstance(seed, as_state(xy[:-1]), (float(xy[-1, 0]), float(xy[-1, 1])))

    def initial_state(self, instance: ReconfigurationInstance) -> State:
        return instance.obstacles

    def blocking(self, instance: ReconfigurationInstance, state: State) -> Blocking:
        return blocking(reconfiguration_world(), as_state(state), instance.target)

    def is_goal(self, instance: ReconfigurationInstance, state: State) -> bool:
        return self.blocking(instance, state).count == 0

    def step_many(self, instance: ReconfigurationInstance, state: State, actions: np.ndarray) -> list[Transition]:
        actions = np.asarray(actions, float).reshape(-1, 3)
        state = as_state(state)
        if len(state) != N_OBSTACLES:
            raise ValueError(f"a state holds {N_OBSTACLES} obstacle (x, y), got {len(state)}")
        choices = self._choices(actions[:, 0])
        reasons = numpy_rejection(state, instance.target, choices, actions[:, 1:])
        world = reconfiguration_world()

        def arm_reason(action: np.ndarray) -> str | None:
            i, x, y = int(action[0]), float(action[1]), float(action[2])
            reason = pick_reason(world, state, instance.target, i, self.ik)
            if reason is None:
                world.pose_scene(state, instance.target)
                reason = fast_arm_check(world, x, y, skip=i, ik=self.ik).reason
            return reason

        def moved(action: np.ndarray) -> State:
            i = int(action[0])
            return state[:i] + ((float(action[1]), float(action[2])),) + state[i + 1 :]

        return checked_transitions(actions, reasons, arm_reason, moved)

    def cheap_refusals(self, instance: ReconfigurationInstance, state: State, actions: np.ndarray) -> np.ndarray:
        actions = np.asarray(actions, float).reshape(-1, 3)
        reasons = numpy_rejection(as_state(state), instance.target, self._choices(actions[:, 0]), actions[:, 1:])
        return side_grasp.refused(reasons)

    def _choices(self, column: np.ndarray) -> np.ndarray:
        choices = column.astype(int)
        if np.any(choices < 0) or np.any(choices >= self.n_choices) or np.any(choices != column):
            raise ValueError(f"action[0]: must be an obstacle index in 0..{self.n_choices - 1} (got {column})")
        return choices

    def heuristic(self, instance: ReconfigurationInstance, state: State) -> float:
        return float(self.blocking(instance, state).count)

    def context(self, instance: ReconfigurationInstance, state: State) -> np.ndarray:
        return np.array(list(as_state(state)) + [instance.target], dtype=np.float32)

    def omega(self, instance: ReconfigurationInstance) -> np.ndarray:
        return np.array(list(instance.obstacles) + [instance.target], dtype=float).ravel()

    def choice_view(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The moved obstacle where it stands and its placement, both relative to the target:
        (n, 4) rows of actions (n, 3) at contexts (n, N_OBSTACLES + 1, 2) (``context``)."""
        contexts, actions = np.asarray(contexts, float), np.asarray(actions, float)
        target = contexts[:, -1]
        moved = contexts[np.arange(len(actions)), self._choices(actions[:, 0])]
        return np.concatenate([moved - target, actions[:, 1:] - target], axis=1)

    def choice_view_box(self) -> tuple[np.ndarray, np.ndarray]:
        span = REGION_HIGH - REGION_LOW  # two points of the region differ by at most this
        return np.concatenate([-span, -span]), np.concatenate([span, span])

    def complete(self, instance: ReconfigurationInstance, state: State) -> State | None:
        """The goal state ``hill_climb`` reaches from ``state``, or None (no proof of a dead end)."""
        climbed = hill_climb(self, instance, tuple(state))
        return None if climbed is None else climbed[1]

    def uniform_sampler(self) -> UniformReconfigurationSampler:
        return UniformReconfigurationSampler(self.n_choices)


@dataclass(frozen=True)
class UniformReconfigurationSampler:
    """The paper's uninformed sampler: the obstacle uniformly at random, the placement uniform over the bin."""

    n_choices: int = N_OBSTACLES

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        choices = rng.integers(0, self.n_choices, k)
        placements = rng.uniform(REGION_LOW, REGION_HIGH, (k, 2))
        return np.column_stack([choices.astype(float), placements])


def potential(domain: Reconfiguration, instance: ReconfigurationInstance, state: State) -> tuple[int, int]:
    """(blockers, blockers that cannot be picked where they stand): what greedy_reconfigure lowers."""
    blockers = np.flatnonzero(domain.blocking(instance, state).blockers)
    world = reconfiguration_world()
    stuck = sum(
        pick_corridor_blocked(state, instance.target, int(j))
        or pick_reason(world, state, instance.target, int(j), domain.ik) is not None
        for j in blockers
    )
    return len(blockers), stuck


def improving_move(
    domain: Reconfiguration, instance: ReconfigurationInstance, state: State
) -> tuple[np.ndarray, State] | None:
    """The first feasible move (blockers first, candidates in ``greedy_candidates`` order) that
    lowers the potential, with its successor; None if there is none."""
    current = potential(domain, instance, state)
    blockers = domain.blocking(instance, state).blockers
    order = list(np.flatnonzero(blockers)) + list(np.flatnonzero(~blockers))
    candidates = greedy_candidates(instance.target)
    for i in order:
        actions = np.column_stack([np.full(len(candidates), float(i)), candidates])
        cheap = numpy_rejection(state, instance.target, np.full(len(candidates), i), candidates)
        for action in actions[[r is None for r in cheap]]:
            transition = domain.step(instance, state, action)
            if transition.reason is not None and transition.reason.startswith("pick_"):
                break  # this obstacle cannot be picked: try the next one
            if transition.feasible and potential(domain, instance, cast(State, transition.state)) < current:
                return action, cast(State, transition.state)
    return None


def hill_climb(
    domain: Reconfiguration, instance: ReconfigurationInstance, state: State, max_moves: int = MAX_GREEDY_MOVES
) -> tuple[list[np.ndarray], State] | None:
    """The moves that clear the target from ``state`` by hill climbing on ``potential``, and the
    goal state they reach; None when it gets stuck."""
    plan: list[np.ndarray] = []
    while not domain.is_goal(instance, state):
        move = improving_move(domain, instance, state) if len(plan) < max_moves else None
        if move is None:
            return None
        plan.append(move[0])
        state = move[1]
    return plan, state


def greedy_reconfigure(
    domain: Reconfiguration, instance: ReconfigurationInstance, max_moves: int = MAX_GREEDY_MOVES
) -> list[np.ndarray] | None:
    """A plan that clears the target from the initial state (``hill_climb``), or None."""
    climbed = hill_climb(domain, instance, domain.initial_state(instance), max_moves)
    return None if climbed is None else climbed[0]


# ---------------------------------------------------------------- the spec (gandi_tasks.spec)


@dataclass
class ReconfigurationKeys:
    """The keys of conf/domain/reconfiguration.yaml."""

    min_blockers: int = field(default=MISSING, metadata=metadata(Role.PROBLEM, range=Range(1, high=N_OBSTACLES)))
    sampler_buffer: int = field(default=MISSING, metadata=metadata(Role.SAMPLER, range=at_least(1)))
    sampler_lookahead: int = field(default=MISSING, metadata=metadata(Role.SAMPLER, range=at_least(0)))
    ik: str = field(default="analytic", metadata=IK)


def from_config(domain_cfg: Mapping[str, Any]) -> Reconfiguration:
    """The domain of conf/domain/reconfiguration.yaml; ``ik`` defaults to the class's."""
    return Reconfiguration(
        min_blockers=int(domain_cfg["min_blockers"]), **{k: domain_cfg[k] for k in ("ik",) if k in domain_cfg}
    )


@functools.lru_cache(maxsize=4)
def unreachable_cells(step: float | None = None) -> Cells:
    """Where the empty bin has no collision-free side grasp: the domain's own arm check
    (``fast_arm_check``: IK from the seed table, then the collision check against the bin and
    the arm itself) at the centres of a ``step`` grid (default: the seed table's) over the
    obstacle centres' range. Builds the world on first use; the grid takes well under a second."""
    step = SEED_GRID_STEP if step is None else float(step)
    half = OBSTACLE_SIZE / 2
    xs = np.arange(REGION_LOW[0] + half, REGION_HIGH[0] - half + 1e-9, step)
    ys = np.arange(REGION_LOW[1] + half, REGION_HIGH[1] - half + 1e-9, step)
    world = reconfiguration_world()
    world.pose_scene((), None)
    mask = np.array([[fast_arm_check(world, float(x), float(y), None).reason is not None for x in xs] for y in ys])
    edges = lambda centres: np.concatenate([centres - step / 2, centres[-1:] + step / 2])  # noqa: E731
    return Cells(edges(xs), edges(ys), mask, "no collision-free side grasp (empty bin)")


def solution_moves(on_contexts: np.ndarray, on_actions: np.ndarray) -> np.ndarray:
    """(n, 2, 2) from-to (x, y) of the moves on a solution path: move i takes obstacle
    ``on_actions[i, 0]`` from where it stands in ``on_contexts[i]`` (the state it was sampled in)
    to ``on_actions[i, 1:]``."""
    contexts = np.asarray(on_contexts, float).reshape(len(on_contexts), -1, 2)
    actions = np.asarray(on_actions, float).reshape(len(on_actions), -1)
    if len(actions) == 0:
        return np.zeros((0, 2, 2))
    choices = actions[:, 0].astype(int)
    return np.stack([contexts[np.arange(len(actions)), choices], actions[:, 1:3]], axis=1)


def scene(context: np.ndarray, moves: np.ndarray | None = None, unreachable: bool = True) -> list[Shape]:
    """The bin, the region without a collision-free side grasp in the empty bin, the obstacles
    and the target as ``context`` ((6, 2): five obstacles, then the target) places them, and the
    ``moves`` of a solution (n, 2, 2)."""
    half_width = float(REGION_HIGH[0] - REGION_LOW[0]) / 2
    shelf = Shelf(
        float(REGION_LOW[0] + half_width),
        half_width,
        float(REGION_HIGH[1]),
        WALL_MARGIN,
        WALL_THICKNESS,
        "placement region",
    )
    xy = np.asarray(context, float).reshape(-1, 2)
    shapes: list[Shape] = [unreachable_cells()] if unreachable else []
    shapes += [
        shelf,
        Squares(xy[:N_OBSTACLES], OBSTACLE_SIZE, "obstacle", "obstacles (initial state)"),
        Squares(xy[N_OBSTACLES:], TARGET_SIZE, "target", "target"),
    ]
    if moves is not None and len(moves):
        shapes.append(Moves(np.asarray(moves, float), "solution's moves, in order"))
    return shapes


def sample_layout(domain: Reconfiguration) -> SampleLayout:
    """The placements over the bin in its initial state, with the solution's moves as arrows."""

    def instance_scene(instance: FigureInstance) -> list[Shape]:
        actions = np.asarray(instance.on_actions)
        full = actions.ndim == 2 and actions.shape[1] == 3  # (choice, x, y): the moves can be drawn
        return scene(instance.context, solution_moves(instance.on_contexts, actions) if full else None)

    pad = WALL_MARGIN + WALL_THICKNESS + 0.01
    limits = (
        (float(REGION_LOW[0] - pad), float(REGION_HIGH[0] + pad)),
        (-0.02, float(REGION_HIGH[1] + WALL_THICKNESS + 0.01)),
    )
    view = SampleView(
        "object placements",
        (0, 1),
        ("x [m]", "y [m]"),
        limits,
        instance_scene,
        target_label="on-target placements (the solution's)",
    )
    return SampleLayout((view,), lambda i: f"initial state; the solution has {len(i.on_actions)} moves")


SPEC = register(
    DomainSpec("reconfiguration", from_config, presets={"reconfiguration": ReconfigurationKeys}, layout=sample_layout)
)
