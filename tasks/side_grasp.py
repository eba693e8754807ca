"""Pieces shared by the side-grasp shelf domains (bin packing, stow, reconfiguration)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from tasks import pybullet_world as pw
from tasks.pybullet_world import PANDA_LOWER, PANDA_UPPER

# Hand pointing +y (into the shelf), fingers closing along x: palm x-axis up, or (rotated
# about the approach) down.
GRASP_ORIENTATIONS = (np.array([0.5, 0.5, 0.5, -0.5]), np.array([-0.5, 0.5, 0.5, 0.5]))

# The shelf bins and the side grasp, the same in the three domains (metres, radians).
WALL_THICKNESS = 0.02
FLOOR_HEIGHT = 0.40  # floor top, above the Panda's link 0
COVER_CLEARANCE = 0.25  # floor top to cover underside
HAND_HALF_WIDTH = 0.10
PALM_SETBACK = 0.04  # palm front face behind the grasp point, along the approach
POSITION_TOLERANCE = 3e-3  # an IK solution is accepted within these of the grasp pose
ANGLE_TOLERANCE = 0.1
SEED_GRID_STEP = 0.025  # the IK seed tables' grid of placements


def grasp_position(x: float, y: float, grasp_height: float) -> np.ndarray:
    """The grasp target for an object centred at (x, y) on the floor, ``grasp_height`` above it."""
    return np.array([x, y, FLOOR_HEIGHT + grasp_height])


def solve_side_grasp(client: int, robot: int, position: np.ndarray, orientation: int, seed: np.ndarray,
                     rounds: int) -> np.ndarray | None:
    """Joints that put the hand at ``position`` in GRASP_ORIENTATIONS[orientation], from ``seed``."""
    return pw.inverse_kinematics(client, robot, position, GRASP_ORIENTATIONS[orientation], seed, rounds=rounds,
                                 position_tolerance=POSITION_TOLERANCE, angle_tolerance=ANGLE_TOLERANCE)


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


def first_collision_free(seeds: Sequence[tuple[np.ndarray, int]],
                         solve: Callable[[np.ndarray, int], np.ndarray | None],
                         collides: Callable[[], bool],
                         orientations: Sequence[np.ndarray]) -> ArmCheck:
    """Try each (joint seed, orientation index): one IK solve, then the collision check of the
    arm as posed; the first collision-free solution wins. Otherwise the reason says whether
    no seed converged ("no_ik") or every converged one collided ("arm_collision")."""
    result = ArmCheck("no_ik")
    for seed, orientation in seeds:
        start = time.perf_counter()
        joints = solve(seed, orientation)
        mid = time.perf_counter()
        result.ik_seconds += mid - start
        if joints is None:
            continue
        hit = collides()
        result.collision_seconds += time.perf_counter() - mid
        if not hit:
            return ArmCheck(None, joints, orientations[orientation], result.ik_seconds, result.collision_seconds)
        result.reason = "arm_collision"
    return result


GridSeedTable = dict[tuple[int, int], list[tuple[np.ndarray, int]]]


def build_grid_seed_table(xs: np.ndarray, ys: np.ndarray,
                          solve: Callable[[float, float, np.ndarray, int, int], np.ndarray | None],
                          collides: Callable[[], bool], rng: np.random.Generator, *,
                          restarts: int = 40, per_cell: int = 3) -> GridSeedTable:
    """Collision-free grasp solutions (joints, orientation index) for a fixed base, per grid
    point (xs[ix], ys[iy]), as the bin packing table is built.

    ``solve(x, y, seed, orientation, rounds)`` runs IK and leaves the arm posed; ``collides()``
    tests the arm as posed. Points are visited front row first, left to right; each is seeded
    from its already-built neighbours (two IK rounds) and falls back to ``restarts`` random
    restarts (three rounds) only when continuation finds nothing. Up to ``per_cell`` solutions
    at least 0.3 rad apart in some joint are kept, so one arm branch blocked later may leave another.
    """
    table: GridSeedTable = {}
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            neighbours = [s for cell in ((ix - 1, iy), (ix, iy - 1), (ix - 1, iy - 1), (ix + 1, iy - 1))
                          for s in table.get(cell, [])]
            found: list[tuple[np.ndarray, int]] = []
            for joints, orientation in neighbours:
                if len(found) >= per_cell:
                    break
                _add_distinct(found, solve(float(x), float(y), joints, orientation, 2), orientation, collides)
            for attempt in range(restarts):
                if found:
                    break
                seed = rng.uniform(PANDA_LOWER, PANDA_UPPER)
                _add_distinct(found, solve(float(x), float(y), seed, attempt % 2, 3), attempt % 2, collides)
            table[(ix, iy)] = found
    return table


def _add_distinct(found: list[tuple[np.ndarray, int]], joints: np.ndarray | None, orientation: int,
                  collides: Callable[[], bool]) -> None:
    """Keep a just-solved (still posed) configuration if collision-free and unlike those found."""
    if joints is None or collides():
        return
    if all(np.max(np.abs(joints - other)) > 0.3 for other, _ in found):
        found.append((joints, orientation))


def grid_seeds(table: GridSeedTable, xs: np.ndarray, ys: np.ndarray, x: float, y: float,
               limit: int | None = None) -> list[tuple[np.ndarray, int]]:
    """Stored solutions of the four grid points around (x, y), nearest first (at most ``limit``)."""
    step_x, step_y = xs[1] - xs[0], ys[1] - ys[0]
    fx, fy = (x - xs[0]) / step_x, (y - ys[0]) / step_y
    ix0 = int(np.clip(np.floor(fx), 0, len(xs) - 2))
    iy0 = int(np.clip(np.floor(fy), 0, len(ys) - 2))
    corners = sorted(((ix0 + a, iy0 + b) for a in (0, 1) for b in (0, 1)),
                     key=lambda c: (c[0] - fx) ** 2 + (c[1] - fy) ** 2)
    seeds = [seed for corner in corners for seed in table.get(corner, [])]
    return seeds if limit is None else seeds[:limit]


def square_overlaps(xy: np.ndarray, half: float, centres: np.ndarray, halves: np.ndarray,
                    active: np.ndarray | None = None) -> np.ndarray:
    """(k,) bools: the axis-aligned squares of half side ``half`` centred at xy (k, 2) overlap,
    with positive area, a blocker (centres (m, 2), half sides (m,)); ``active`` (k, m) masks
    which blockers count for each candidate."""
    if len(centres) == 0:
        return np.zeros(len(xy), bool)
    gap = np.abs(xy[:, None, :] - centres[None, :, :])
    hit = np.all(gap < (half + halves)[None, :, None] - 1e-9, axis=-1)
    return np.any(hit if active is None else hit & active, axis=1)


def corridor_hits(xy: np.ndarray, centres: np.ndarray, halves: np.ndarray, hand_half_width: float = 0.10,
                  palm_setback: float = 0.04) -> np.ndarray:
    """(k, m) bools: blocker j meets the strip the hand sweeps from the open front (y = 0) to a
    side grasp at xy[i]: x within ``hand_half_width`` of the grasp, y up to the palm's front
    face ``palm_setback`` behind it (everything stands on the floor and is taller than the
    hand, so there is no z test)."""
    hits_x = np.abs(centres[None, :, 0] - xy[:, None, 0]) - halves[None, :] < hand_half_width
    hits_y = centres[None, :, 1] - halves[None, :] < xy[:, None, 1] - palm_setback
    return hits_x & hits_y


def corridor_blocked(xy: np.ndarray, centres: np.ndarray, halves: np.ndarray, active: np.ndarray | None = None,
                     hand_half_width: float = 0.10, palm_setback: float = 0.04) -> np.ndarray:
    """(k,) bools: a blocker meets the corridor to each grasp (see ``corridor_hits``);
    ``active`` (k, m) masks which blockers count for each candidate."""
    if len(centres) == 0:
        return np.zeros(len(xy), bool)
    hit = corridor_hits(xy, centres, halves, hand_half_width, palm_setback)
    return np.any(hit if active is None else hit & active, axis=1)
