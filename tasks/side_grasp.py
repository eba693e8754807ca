"""Pieces shared by the side-grasp shelf domains (bin packing, stow, reconfiguration): the shelf
constants, the side grasp and its IK call, the arm checks, the IK seed tables, the numpy
footprint and corridor tests, a world base (``ShelfWorld``) and a domain base (``ShelfDomain``)."""

from __future__ import annotations

import collections
import functools
import time
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gandi_tasks import pybullet_world as pw
from gandi_tasks.base import DomainBase, Transition
from gandi_tasks.grasp_pretest import GraspVerdict, grasp_target, unposed_acceptance
from gandi_tasks.pybullet_world import PANDA_LOWER, PANDA_UPPER

# Hand pointing +y (into the shelf), fingers closing along x: palm x-axis up, or (rotated
# about the approach) down.
GRASP_ORIENTATIONS = (np.array([0.5, 0.5, 0.5, -0.5]), np.array([-0.5, 0.5, 0.5, 0.5]))
GRASP_ORIENTATION_TUPLES = tuple(pw.plain(q) for q in GRASP_ORIENTATIONS)  # the same, as pybullet parses fastest

# The shelf bins and the side grasp, the same in the three domains (metres, radians).
WALL_THICKNESS = 0.02
FLOOR_HEIGHT = 0.40  # floor top, above the Panda's link 0
COVER_CLEARANCE = 0.25  # floor top to cover underside
BODY_HEIGHT = 0.12  # every object, obstacle and target standing on a shelf floor
GRASP_HEIGHT = BODY_HEIGHT / 2  # the grasp point above the floor: the body's centre
PANDA_BASE_YAW = np.pi / 2  # the arm faces +y, into the shelf
PARKED = (0.0, 0.0, -10.0)  # where unused bodies wait
HAND_HALF_WIDTH = 0.10
PALM_SETBACK = 0.04  # palm front face behind the grasp point, along the approach
POSITION_TOLERANCE = 3e-3  # an IK solution is accepted within these of the grasp pose
ANGLE_TOLERANCE = 0.1
SEED_GRID_STEP = 0.025  # the IK seed tables' grid of placements
GRID_SEED_RESTARTS = 40  # a fixed base's grid table: random restarts where continuation fails
GRID_SEEDS_PER_CELL = 3
DISTINCT_JOINTS = 0.3  # two solutions are distinct when some joint differs by more (rad)
REFERENCE_RESTARTS = 100
# How the fast arm checks solve IK (domain config ``domain.ik``): "pybullet", one round of
# pybullet's damped IK from each table seed; "analytic", panda_py's closed form with joint 7 as
# the free parameter, at each table seed's joint 7 and branch, then at joint 7 moved by
# ANALYTIC_Q7_OFFSETS in all four branches (``analytic_solutions``).
IK_METHODS = ("pybullet", "analytic")
DEFAULT_IK = "analytic"  # faster than "pybullet" and missing fewer grasps (benchmarks/planner_throughput.py)
ANALYTIC_Q7_OFFSETS = (-1.0, 1.0, -2.0, 2.0)
SAME_SOLUTION = 0.02  # an analytic solution within this of one already tried (every joint, rad) is not retried

Seed = tuple[np.ndarray, int]  # joints, orientation index
Cell = tuple[int, int]
SeedTable = dict[Cell, list[Seed]]
GridSeedTable = SeedTable
# solve_at(x, y, seed, orientation, rounds): IK for a grasp at (x, y), leaving the arm posed
SolveAt = Callable[[float, float, np.ndarray, int, int], np.ndarray | None]
Solve = Callable[[np.ndarray, int, int], np.ndarray | None]  # the same at one fixed (x, y)


def grasp_position(x: float, y: float, grasp_height: float = GRASP_HEIGHT) -> np.ndarray:
    """The grasp target for an object centred at (x, y) on the floor, ``grasp_height`` above it."""
    return np.array([x, y, FLOOR_HEIGHT + grasp_height])


def solve_side_grasp(
    client: int, robot: int, position: np.ndarray, orientation: int, seed: np.ndarray, rounds: int
) -> np.ndarray | None:
    """Joints that put the hand at ``position`` in GRASP_ORIENTATIONS[orientation], from ``seed``."""
    return pw.inverse_kinematics(
        client,
        robot,
        position,
        GRASP_ORIENTATIONS[orientation],
        seed,
        rounds=rounds,
        position_tolerance=POSITION_TOLERANCE,
        angle_tolerance=ANGLE_TOLERANCE,
    )


def check_ik_method(ik: object) -> None:
    """ValueError unless ``ik`` is one of IK_METHODS (the message starts with the config key)."""
    if ik not in IK_METHODS:
        raise ValueError(f"ik: must be one of {list(IK_METHODS)} (got {ik!r})")


def random_joints(rng: np.random.Generator) -> np.ndarray:
    """A uniform arm configuration within the Panda's limits (an IK restart)."""
    return rng.uniform(PANDA_LOWER, PANDA_UPPER)


def centre_axes(low: np.ndarray, high: np.ndarray, half: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """x and y of a ``step`` grid of the centres, from the low corner, that keep a square of
    half side ``half`` inside the box [low, high]."""
    xs = np.arange(low[0] + half, high[0] - half + 1e-9, step)
    ys = np.arange(low[1] + half, high[1] - half + 1e-9, step)
    return xs, ys


# ---------------------------------------------------------------- arm checks


@dataclass
class ArmCheck:
    """Outcome of the IK and collision checks for one placement (and base, where it moves)."""

    reason: str | None  # None, "no_ik" or "arm_collision"
    joints: np.ndarray | None = None
    orientation: np.ndarray | None = None
    ik_seconds: float = 0.0
    collision_seconds: float = 0.0


def first_failures(n: int, checks: Sequence[tuple[str, np.ndarray]]) -> list[str | None]:
    """For each of n candidates, the name of the first check (in the given order) it fails,
    or None if it passes them all; ``checks`` holds (reason, failed-mask) pairs."""
    reasons: list[str | None] = [None] * n
    for name, failed in checks:
        for i in np.flatnonzero(failed):
            if reasons[i] is None:
                reasons[i] = name
    return reasons


def refused(reasons: Sequence[str | None]) -> np.ndarray:
    """Which of ``first_failures``' candidates failed a check, as booleans (``cheap_refusals``)."""
    return np.array([reason is not None for reason in reasons], dtype=bool)


def first_collision_free(
    seeds: Iterable[Seed],
    solve: Callable[[np.ndarray, int], np.ndarray | None],
    collides: Callable[[], bool],
    orientations: Sequence[np.ndarray],
) -> ArmCheck:
    """Try each (joint seed, orientation index): one IK solve, then the collision check of the
    arm as posed; the first collision-free solution wins. Otherwise the reason says whether
    no seed converged ("no_ik") or every converged one collided ("arm_collision")."""
    solved = ((solve(seed, orientation), orientation) for seed, orientation in seeds)
    return first_collision_free_solution(((q, o) for q, o in solved if q is not None), collides, orientations)


def first_collision_free_solution(
    solutions: Iterator[tuple[np.ndarray, int]], collides: Callable[[], bool], orientations: Sequence[np.ndarray]
) -> ArmCheck:
    """The collision check of each (joints, orientation index) that ``solutions`` yields, the arm
    posed at them by the time they are yielded; the first collision-free one wins. Otherwise
    "no_ik" if none was yielded, "arm_collision" if all collided. Time spent inside the
    iterator counts as IK time."""
    result = ArmCheck("no_ik")
    while True:
        start = time.perf_counter()
        item = next(solutions, None)
        mid = time.perf_counter()
        result.ik_seconds += mid - start
        if item is None:
            return result
        joints, orientation = item
        hit = collides()
        result.collision_seconds += time.perf_counter() - mid
        if not hit:
            return ArmCheck(None, joints, orientations[orientation], result.ik_seconds, result.collision_seconds)
        result.reason = "arm_collision"


def first_free_analytic_solution(
    client: int,
    robot: int,
    position: np.ndarray,
    seeds: Sequence[Seed],
    collides: Callable[[], bool],
    verdict: GraspVerdict | None = None,
) -> ArmCheck:
    """``first_collision_free_solution`` of ``analytic_solutions``, the collision test handed to
    the search (which then tests collisions before forward kinematics): the same outcome.
    ``verdict``: a collision pre-test's at the grasp (see ``analytic_solutions``)."""
    collision_seconds = 0.0

    def timed_collides() -> bool:
        nonlocal collision_seconds
        start = time.perf_counter()
        hit = collides()
        collision_seconds += time.perf_counter() - start
        return hit

    start = time.perf_counter()
    solutions = analytic_solutions(client, robot, position, seeds, collides=timed_collides, verdict=verdict)
    try:
        joints, orientation = next(solutions)
        reason, grasp = None, GRASP_ORIENTATIONS[orientation]
    except StopIteration as spent:
        joints, reason, grasp = None, "arm_collision" if spent.value else "no_ik", None
    ik_seconds = time.perf_counter() - start - collision_seconds
    return ArmCheck(reason, joints, grasp, ik_seconds, collision_seconds)


def analytic_solutions(
    client: int,
    robot: int,
    position: np.ndarray,
    seeds: Sequence[Seed],
    q7_offsets: Sequence[float] = ANALYTIC_Q7_OFFSETS,
    collides: Callable[[], bool] | None = None,
    verdict: GraspVerdict | None = None,
) -> Generator[tuple[np.ndarray, int], None, bool]:
    """Side-grasp solutions at ``position`` by panda_py's closed-form IK, each yielded with its
    orientation index once the arm is posed at it and pybullet's forward kinematics has put the
    grasp link within POSITION_TOLERANCE and ANGLE_TOLERANCE of the target (what the pybullet
    IK accepts).

    First each seed's own branch at the seed's joint 7 (the solution nearest the seed, which the
    table found collision-free in the empty scene); then, for the first seed of each
    orientation, all four branches (those within the limits, nearest the seed first) at its
    joint 7 moved by each of ``q7_offsets`` (within joint 7's limits). A solution within
    SAME_SOLUTION of one already tried is skipped: it would collide the same way. Each of the
    two stages is solved and sifted at once, the second only when the first is spent; its
    candidates are then posed and tested one by one, in order.

    With ``collides`` (the collision test of the arm as posed), only the solutions that pass it
    are yielded, and the generator returns whether some solution collided: what a check needs,
    its first collision-free solution, or else "arm_collision" or "no_ik". Each candidate is then
    tested for collision first, and forward kinematics decides only where the verdict needs it:
    for a free candidate, and for colliding ones until one of them is a solution.

    A ``verdict`` (``grasp_pretest.GraspVerdict``, a conservative collision pre-test at the
    grasp) spares ``collides`` where it proves the answer: in its doomed orientations every
    solution that forward kinematics accepts collides, so their candidates get forward
    kinematics only (until a solution collided), and once a solution collided and every
    orientation is doomed the generator returns at once; elsewhere a candidate that the
    verdict's ``unposed_errors`` (panda_py's forward kinematics) show to collide surely is
    neither posed nor asked.
    """
    if not seeds:
        return False
    targets = grasp_targets(client, robot, position, [o for _, o in seeds])
    tried = TriedSolutions()
    goal = tuple(position.tolist())
    collided = False  # a solution collided

    doomed = () if verdict is None else verdict.doomed
    grasp_goal = functools.cache(lambda orientation: grasp_target(targets[orientation]))
    hopeless = collides is not None and all(o in doomed for _, o in seeds)  # no solution can be free

    def stages() -> Iterator[tuple[np.ndarray, list[int]]]:
        if hopeless:  # the first accepted solution settles it: solve seed by seed
            yield from (own_branch_candidates([seed], targets) for seed in seeds)
        else:
            yield own_branch_candidates(seeds, targets)
        yield other_branch_candidates(seeds, targets, q7_offsets)

    def accepts(q: np.ndarray, grasp: tuple[float, ...]) -> bool:
        return pw.joints_accepted(client, robot, q, goal, grasp, POSITION_TOLERANCE, ANGLE_TOLERANCE)

    def accepts_unposed(q: np.ndarray, orientation: int, estimate: tuple[float, float] | None = None) -> bool:
        """``accepts``, by panda_py's forward kinematics (``estimate``, the errors) where they decide."""
        kinematics = None if verdict is None else verdict.kinematics
        if estimate is None and kinematics is not None:
            estimate = kinematics.errors(q, grasp_goal(orientation))
        decided = None if estimate is None else unposed_acceptance(estimate, POSITION_TOLERANCE, ANGLE_TOLERANCE)
        return accepts(q, GRASP_ORIENTATION_TUPLES[orientation]) if decided is None else decided

    for joints, orientations in stages():
        for i in tried.add_new(joints):
            q, orientation = joints[i], orientations[i]
            grasp = GRASP_ORIENTATION_TUPLES[orientation]
            if collides is None:
                if accepts(q, grasp):
                    yield q, orientation
                continue
            if orientation in doomed:
                if not collided:
                    collided = accepts_unposed(q, orientation)
                    if collided and hopeless:
                        return True
                continue
            estimate = None if verdict is None else verdict.unposed_errors(q, orientation, grasp_goal(orientation))
            if estimate is not None:  # surely collides: the arm need not be posed
                collided = collided or accepts_unposed(q, orientation, estimate)
                continue
            pw.pose_arm(client, robot, q)
            if not collides():
                if pw.pose_accepted(client, robot, goal, grasp, POSITION_TOLERANCE, ANGLE_TOLERANCE):
                    yield q, orientation
            elif not collided:
                collided = pw.pose_accepted(client, robot, goal, grasp, POSITION_TOLERANCE, ANGLE_TOLERANCE)
    return collided


def grasp_targets(client: int, robot: int, position: np.ndarray, orientations: Iterable[int]) -> dict[int, np.ndarray]:
    """panda_py's end-effector target (``pybullet_world.analytic_ik_target``) for a grasp at
    ``position`` in each of the orientation indices, the robot's base pose read once."""
    inverse, goal = pw.inverse_base_link_pose(client, robot), pw.plain(position)
    return {
        o: pw.analytic_ik_target(client, robot, goal, GRASP_ORIENTATION_TUPLES[o], inverse)
        for o in dict.fromkeys(orientations)
    }


def own_branch_candidates(seeds: Sequence[Seed], targets: dict[int, np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """The first stage of ``analytic_solutions``: each seed's own-branch solution at its joint 7,
    those within the limits, in seed order, (n, 7), and their orientation indices."""
    joints, valid = pw.own_branch_ik([targets[o] for _, o in seeds], [q for q, _ in seeds])
    return joints[valid], [o for (_, o), ok in zip(seeds, valid.tolist()) if ok]


def other_branch_candidates(
    seeds: Sequence[Seed], targets: dict[int, np.ndarray], q7_offsets: Sequence[float]
) -> tuple[np.ndarray, list[int]]:
    """The second stage of ``analytic_solutions``: for the first seed of each orientation, every
    branch within the limits at each of its moved joint 7s (within joint 7's limits), nearest
    the seed first, (m, 7), and their orientation indices."""
    first: dict[int, np.ndarray] = {}
    for seed, orientation in seeds:
        first.setdefault(orientation, seed)
    low, high = PANDA_LOWER[6], PANDA_UPPER[6]
    calls = [
        (orientation, seed, q7)
        for orientation, seed in first.items()
        for q7 in (seed[6] + offset for offset in q7_offsets)
        if low <= q7 <= high
    ]
    if not calls:
        return np.zeros((0, 7)), []
    orientations, inits, q7s = zip(*calls)
    joints, call = pw.all_branches_ik([targets[o] for o in orientations], inits, q7s)
    return joints, [orientations[c] for c in call.tolist()]


class TriedSolutions:
    """The analytic solutions tried so far at one grasp: a candidate within SAME_SOLUTION (every
    joint) of one of them is not tried again."""

    def __init__(self) -> None:
        self.joints: list[list[float]] = []

    def add_new(self, candidates: np.ndarray) -> list[int]:
        """Indices of the candidates (n, 7), in order, that are not within SAME_SOLUTION of a tried
        solution or of an earlier new one; these join the tried. (Plain floats: a pair mostly
        differs by more at its first joint already, and numpy's per-call cost is most of a
        test of a few rows.)"""
        new = []
        for i, joints in enumerate(candidates.tolist()):
            if not self.near(joints):
                self.joints.append(joints)
                new.append(i)
        return new

    def near(self, joints: list[float]) -> bool:
        """Some tried solution has every joint within SAME_SOLUTION of ``joints``."""
        for other in self.joints:
            for a, b in zip(joints, other):
                if abs(a - b) > SAME_SOLUTION:
                    break
            else:
                return True
        return False


def restarted_check(
    fast: ArmCheck,
    solve: Solve,
    collides: Callable[[], bool],
    rng: np.random.Generator,
    restarts: int = REFERENCE_RESTARTS,
) -> ArmCheck:
    """The slow reference check behind a fast one: ``fast`` if it passed, else ``restarts``
    random restarts (four IK rounds, orientations alternating), the first collision-free one
    winning. A failure is "arm_collision" if any solution (the fast check's too) collided."""
    if fast.reason is None:
        return fast
    seeds = ((random_joints(rng), attempt % 2) for attempt in range(restarts))
    slow = first_collision_free(
        seeds, lambda seed, orientation: solve(seed, orientation, 4), collides, GRASP_ORIENTATIONS
    )
    if slow.reason is None:
        return slow
    return ArmCheck("arm_collision" if "arm_collision" in (fast.reason, slow.reason) else "no_ik")


# ---------------------------------------------------------------- IK seed tables


def add_distinct(found: list[Seed], joints: np.ndarray | None, orientation: int, collides: Callable[[], bool]) -> bool:
    """Keep a just-solved (still posed) configuration if collision-free and unlike those found;
    True if it was kept."""
    if joints is None or collides():
        return False
    if any(np.max(np.abs(joints - other)) <= DISTINCT_JOINTS for other, _ in found):
        return False
    found.append((joints, orientation))
    return True


def add_restarts(
    found: list[Seed],
    solve: Solve,
    collides: Callable[[], bool],
    rng: np.random.Generator,
    attempts: int,
    enough: int,
    rounds: int,
) -> None:
    """Random restarts (``rounds`` IK rounds, orientations alternating) into ``found`` until it
    holds ``enough`` solutions or ``attempts`` are spent."""
    for attempt in range(attempts):
        if len(found) >= enough:
            break
        add_distinct(found, solve(random_joints(rng), attempt % 2, rounds), attempt % 2, collides)


def seed_cell(
    solve: Solve,
    collides: Callable[[], bool],
    neighbours: Sequence[Seed],
    rng: np.random.Generator,
    *,
    restarts: int,
    per_cell: int,
) -> list[Seed]:
    """Up to ``per_cell`` distinct collision-free solutions for one table cell: continuation from
    the neighbours' solutions (two IK rounds each), then, only when that finds none, up to
    ``restarts`` random restarts (three rounds)."""
    found: list[Seed] = []
    for joints, orientation in neighbours:
        if len(found) >= per_cell:
            break
        add_distinct(found, solve(joints, orientation, 2), orientation, collides)
    add_restarts(found, solve, collides, rng, restarts, 1, rounds=3)
    return found


def build_grid_seed_table(
    xs: np.ndarray,
    ys: np.ndarray,
    solve_at: SolveAt,
    collides: Callable[[], bool],
    rng: np.random.Generator,
    *,
    restarts: int = GRID_SEED_RESTARTS,
    per_cell: int = GRID_SEEDS_PER_CELL,
) -> SeedTable:
    """Collision-free grasp solutions (joints, orientation index) for a fixed base, per grid
    point (xs[ix], ys[iy]) (bin packing, reconfiguration).

    ``solve_at`` runs IK and leaves the arm posed; ``collides()`` tests the arm as posed. Points
    are visited front row first, left to right, each filled by ``seed_cell`` from its
    already-built neighbours (left, front, and the two front diagonals). Up to ``per_cell``
    solutions are kept, so one arm branch blocked later may leave another.
    """
    table: SeedTable = {}
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            neighbours = [
                s
                for cell in ((ix - 1, iy), (ix, iy - 1), (ix - 1, iy - 1), (ix + 1, iy - 1))
                for s in table.get(cell, [])
            ]
            solve = functools.partial(solve_at, float(x), float(y))
            table[(ix, iy)] = seed_cell(solve, collides, neighbours, rng, restarts=restarts, per_cell=per_cell)
    return table


def _around(cell: Cell) -> list[Cell]:
    """The 3 x 3 block of cells centred on ``cell`` (itself included), row by row."""
    return [(cell[0] + di, cell[1] + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)]


def build_flood_seed_table(
    cells: set[Cell],
    start: Cell,
    point: Callable[[Cell], tuple[float, float]],
    solve_at: SolveAt,
    collides: Callable[[], bool],
    rng: np.random.Generator,
    *,
    start_restarts: int,
    restarts: int,
    per_cell: int,
    max_neighbours: int,
) -> SeedTable:
    """Grasp solutions per cell of ``cells`` (grasp point ``point(cell)``), filled breadth first
    from ``start`` (stow's table of base-to-placement offsets).

    ``start`` gets up to ``start_restarts`` random restarts (four IK rounds) until it holds
    ``per_cell`` solutions; every other cell is filled by ``seed_cell`` from at most
    ``max_neighbours`` solutions of its built 8-neighbourhood. Cells without a solution stay
    empty and stop the spread.
    """
    table: SeedTable = {start: []}
    add_restarts(
        table[start], functools.partial(solve_at, *point(start)), collides, rng, start_restarts, per_cell, rounds=4
    )
    queue = collections.deque([start])
    while queue:
        for cell in _around(queue.popleft()):
            if cell in table or cell not in cells:
                continue
            neighbours = [s for other in _around(cell) for s in table.get(other, [])][:max_neighbours]
            solve = functools.partial(solve_at, *point(cell))
            table[cell] = seed_cell(solve, collides, neighbours, rng, restarts=restarts, per_cell=per_cell)
            if table[cell]:
                queue.append(cell)
    return table


def _corner_seeds(table: SeedTable, fx: float, fy: float, ix0: int, iy0: int, limit: int | None) -> list[Seed]:
    """Stored solutions of the cells (ix0 + {0, 1}, iy0 + {0, 1}), nearest to (fx, fy) first."""
    corners = sorted(
        ((ix0 + a, iy0 + b) for a in (0, 1) for b in (0, 1)), key=lambda c: (c[0] - fx) ** 2 + (c[1] - fy) ** 2
    )
    seeds = [seed for corner in corners for seed in table.get(corner, [])]
    return seeds if limit is None else seeds[:limit]


def grid_seeds(
    table: SeedTable, xs: np.ndarray, ys: np.ndarray, x: float, y: float, limit: int | None = None
) -> list[Seed]:
    """Stored solutions of the four grid points around (x, y), nearest first (at most ``limit``)."""
    fx, fy = (x - xs[0]) / (xs[1] - xs[0]), (y - ys[0]) / (ys[1] - ys[0])
    ix0 = int(np.clip(np.floor(fx), 0, len(xs) - 2))
    iy0 = int(np.clip(np.floor(fy), 0, len(ys) - 2))
    return _corner_seeds(table, fx, fy, ix0, iy0, limit)


def offset_seeds(
    table: SeedTable, dx: float, dy: float, limit: int | None = None, step: float = SEED_GRID_STEP
) -> list[Seed]:
    """Stored solutions of the four cells around the offset (dx, dy) of a table whose cell (i, j)
    is the offset (i, j) * step, nearest first (at most ``limit``)."""
    fx, fy = dx / step, dy / step
    return _corner_seeds(table, fx, fy, int(np.floor(fx)), int(np.floor(fy)), limit)


@dataclass(frozen=True)
class SeededOffsets:
    """The cells of an offset seed table that hold solutions, as a grid: ``admits`` answers
    ``bool(offset_seeds(table, dx, dy))`` (some solution around the offset) for many offsets at once."""

    low: tuple[int, int]  # the grid's first cell
    seeded: np.ndarray  # (ni, nj) bools: cell low + (i, j) holds a solution
    step: float = SEED_GRID_STEP

    @classmethod
    def of(cls, table: SeedTable, step: float = SEED_GRID_STEP) -> SeededOffsets:
        cells = np.array([cell for cell, seeds in table.items() if seeds], dtype=int).reshape(-1, 2)
        low = cells.min(axis=0) if len(cells) else np.zeros(2, dtype=int)
        size = cells.max(axis=0) - low + 1 if len(cells) else np.zeros(2, dtype=int)
        # two empty cells around the grid: an offset's corners, clipped to them, find nothing
        seeded = np.zeros(size + 4, dtype=bool)
        seeded[tuple((cells - low + 2).T)] = True
        return cls((int(low[0]), int(low[1])), seeded, step)

    def admits(self, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """(n,) bools: the four cells around each offset (dx[k], dy[k]) hold a solution between them."""
        i, j, g = self._corner(dx, 0), self._corner(dy, 1), self.seeded
        return g[i, j] | g[i + 1, j] | g[i, j + 1] | g[i + 1, j + 1]

    def _corner(self, offsets: np.ndarray, axis: int) -> np.ndarray:
        """Each offset's lower corner cell along ``axis`` as an index of ``seeded``, clipped into its padding."""
        cell = np.floor(np.asarray(offsets) / self.step).astype(int) - self.low[axis]
        return np.maximum(np.minimum(cell, self.seeded.shape[axis] - 4), -2) + 2


# ---------------------------------------------------------------- the world and the domain


@dataclass
class CheckCount:
    """Full arm checks made in this process: ``ShelfWorld.seeded_check`` calls (IK from the seed
    table, then collision checks of its solutions), whoever asks, a sampler's base search too.
    A check answered from a cache (reconfiguration's picks) counts as well, so that a search's
    count does not depend on what the process checked before it."""

    value: int = 0


ARM_CHECKS = CheckCount()


@dataclass
class ShelfWorld:
    """A Panda in its own pybullet client, side-grasping bodies on shelf floors, with its IK seed
    table. A domain's world adds its bodies, how it poses them and what the arm may not touch."""

    client: int
    robot: int
    seed_table: SeedTable = field(default_factory=dict, kw_only=True)
    contacts: pw.ArmContacts = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.contacts = pw.ArmContacts(self.client, self.robot)

    def solve_grasp(self, x: float, y: float, seed: np.ndarray, orientation: int, rounds: int) -> np.ndarray | None:
        """IK for the side grasp of a body centred at (x, y) on the floor; leaves the arm posed."""
        return solve_side_grasp(self.client, self.robot, grasp_position(x, y), orientation, seed, rounds)

    def touches(self, bodies: Sequence[int]) -> bool:
        """True if the arm, as posed now, touches one of ``bodies`` or itself: ``pairwise_collision``
        on each body or ``self_collision``, asked through ``pybullet_world.ArmContacts``."""
        return self.contacts.touches(bodies)

    def grasp_verdict(self, position: np.ndarray) -> GraspVerdict | None:
        """A conservative collision pre-test's verdict at a grasp at ``position``
        (``grasp_pretest``), or None where a world has none."""
        return None

    def seeded_check(
        self, x: float, y: float, seeds: Sequence[Seed], collides: Callable[[], bool], ik: str = DEFAULT_IK
    ) -> ArmCheck:
        """IK from the table seeds, then ``collides()`` per solution: the first collision-free
        grasp wins. ``ik`` (IK_METHODS): one pybullet IK round from each seed, or the analytic
        solutions of ``analytic_solutions``."""
        ARM_CHECKS.value += 1
        if ik == "analytic":
            position = grasp_position(x, y)
            verdict = self.grasp_verdict(position) if seeds else None
            return first_free_analytic_solution(self.client, self.robot, position, seeds, collides, verdict)
        check_ik_method(ik)
        return first_collision_free(
            seeds, lambda seed, orientation: self.solve_grasp(x, y, seed, orientation, 1), collides, GRASP_ORIENTATIONS
        )

    def reference_check(
        self,
        x: float,
        y: float,
        fast: ArmCheck,
        collides: Callable[[], bool],
        rng: np.random.Generator,
        restarts: int = REFERENCE_RESTARTS,
    ) -> ArmCheck:
        """``restarted_check`` at (x, y) behind the fast check's outcome ``fast``."""
        return restarted_check(fast, functools.partial(self.solve_grasp, x, y), collides, rng, restarts)


def checked_transitions(
    actions: np.ndarray,
    reasons: Sequence[str | None],
    arm_reason: Callable[[np.ndarray], str | None],
    successor: Callable[[np.ndarray], Any],
) -> list[Transition]:
    """One Transition per action: infeasible for the cheap checks' reason, else for
    ``arm_reason(action)`` (the pybullet checks, run only here, their arm checks counted in
    the transition), else ``successor(action)``."""
    transitions = []
    for action, reason in zip(actions, reasons):
        checks = 0
        if reason is None:
            before = ARM_CHECKS.value
            reason = arm_reason(action)
            checks = ARM_CHECKS.value - before
        state = successor(action) if reason is None else None
        transitions.append(Transition(state, reason, checks))
    return transitions


def with_placement(state: tuple, action: np.ndarray) -> tuple:
    """``state`` (a tuple of placements) with one more, the action's leading (x, y)."""
    return state + ((float(action[0]), float(action[1])),)


class ShelfDomain(DomainBase):
    """The shelf domains' common DomainBase: ``step`` is ``step_many`` on one action."""

    def step(self, instance: Any, state: Any, action: np.ndarray) -> Transition:
        return self.step_many(instance, state, np.asarray(action, float)[None])[0]

    def step_many(self, instance: Any, state: Any, actions: np.ndarray) -> list[Transition]:
        """Apply k actions from the same state: the domain's own, cheap checks batched first."""
        raise NotImplementedError

    def arm_checks(self) -> int:
        return ARM_CHECKS.value


# ---------------------------------------------------------------- numpy footprints and corridors


def square_overlaps(
    xy: np.ndarray, half: float, centres: np.ndarray, halves: np.ndarray, active: np.ndarray | None = None
) -> np.ndarray:
    """(k,) bools: the axis-aligned squares of half side ``half`` centred at xy (k, 2) overlap,
    with positive area, a blocker (centres (m, 2), half sides (m,)); ``active`` (k, m) masks
    which blockers count for each candidate."""
    if len(centres) == 0:
        return np.zeros(len(xy), bool)
    gap = np.abs(xy[:, None, :] - centres[None, :, :])
    hit = (gap < (half + halves)[None, :, None] - 1e-9).all(axis=-1)
    return (hit if active is None else hit & active).any(axis=1)


def corridor_hits(
    xy: np.ndarray,
    centres: np.ndarray,
    halves: np.ndarray,
    hand_half_width: float = HAND_HALF_WIDTH,
    palm_setback: float = PALM_SETBACK,
) -> np.ndarray:
    """(k, m) bools: blocker j meets the strip the hand sweeps from the open front (y = 0) to a
    side grasp at xy[i]: x within ``hand_half_width`` of the grasp, y up to the palm's front
    face ``palm_setback`` behind it (everything stands on the floor and is taller than the
    hand, so there is no z test)."""
    hits_x = np.abs(centres[None, :, 0] - xy[:, None, 0]) - halves[None, :] < hand_half_width
    hits_y = centres[None, :, 1] - halves[None, :] < xy[:, None, 1] - palm_setback
    return hits_x & hits_y


def corridor_blocked(
    xy: np.ndarray,
    centres: np.ndarray,
    halves: np.ndarray,
    active: np.ndarray | None = None,
    hand_half_width: float = HAND_HALF_WIDTH,
    palm_setback: float = PALM_SETBACK,
) -> np.ndarray:
    """(k,) bools: a blocker meets the corridor to each grasp (see ``corridor_hits``);
    ``active`` (k, m) masks which blockers count for each candidate."""
    if len(centres) == 0:
        return np.zeros(len(xy), bool)
    hit = corridor_hits(xy, centres, halves, hand_half_width, palm_setback)
    return np.any(hit if active is None else hit & active, axis=1)
