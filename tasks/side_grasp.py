"""Pieces shared by the side-grasp shelf domains (bin packing, stow)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

# Hand pointing +y (into the shelf), fingers closing along x: palm x-axis up, or (rotated
# about the approach) down.
GRASP_ORIENTATIONS = (np.array([0.5, 0.5, 0.5, -0.5]), np.array([-0.5, 0.5, 0.5, 0.5]))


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
