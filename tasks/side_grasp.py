"""Pieces shared by the side-grasp shelf domains (bin packing, stow)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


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
