"""How fast and how complete the bin packing feasibility check is (run on one core).

Prints: full feasibility checks per second (IK + arm collision, i.e. placements that passed
the numpy pre-checks), the time split between numpy pre-checks, IK and collision checks, and
the miss rate of the seeded IK: placements feasible per the many-restart reference check but
rejected by the fast one.

    python benchmarks/bin_packing_checks.py [--states 40] [--per-state 25] [--reference 150] [--wide]
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np
from planning_states import random_states

from gandi_tasks import bin_packing as bp

State = bp.State


def full_check_candidates(domain: bp.BinPacking, states, per_state: int, rng: np.random.Generator):
    """(instance, state, x, y) that pass the numpy pre-checks, and the time those took per candidate."""
    candidates, numpy_seconds, tried = [], 0.0, 0
    for instance, state in states:
        actions = rng.uniform(domain.action_low, domain.action_high, (per_state * 4, 2))
        placed = np.array(state, float).reshape(-1, 2)
        start = time.perf_counter()
        reasons = bp.numpy_rejection(actions, placed, instance.size, domain.geometry)
        numpy_seconds += time.perf_counter() - start
        tried += len(actions)
        passing = [a for a, r in zip(actions, reasons) if r is None][:per_state]
        candidates += [(instance, state, float(x), float(y)) for x, y in passing]
    return candidates, numpy_seconds / tried


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=40)
    parser.add_argument("--per-state", type=int, default=25)
    parser.add_argument("--reference", type=int, default=150, help="placements compared against the reference IK")
    parser.add_argument("--restarts", type=int, default=100, help="random restarts of the reference IK")
    parser.add_argument("--wide", action="store_true", help="the paper's 1 m wide bin (BinPacking.wide())")
    args = parser.parse_args()

    domain = bp.BinPacking.wide() if args.wide else bp.BinPacking()
    start = time.perf_counter()
    world = bp.bin_world(domain.geometry)
    print(f"world + seed table ({domain.geometry}): {time.perf_counter() - start:.2f} s")
    rng = np.random.default_rng(0)
    states = random_states(domain, args.states, 50, rng)
    candidates, numpy_per_candidate = full_check_candidates(domain, states, args.per_state, rng)

    ik_s = collision_s = pose_s = 0.0
    outcomes: collections.Counter[str] = collections.Counter()
    checks: list[tuple[bp.BinPackingInstance, State, float, float, str | None]] = []
    wall = time.perf_counter()
    for instance, state, x, y in candidates:
        t0 = time.perf_counter()
        world.set_objects(state, instance.size)
        pose_s += time.perf_counter() - t0
        result = bp.fast_arm_check(world, x, y, len(state))
        ik_s += result.ik_seconds
        collision_s += result.collision_seconds
        outcomes[result.reason or "feasible"] += 1
        checks.append((instance, state, x, y, result.reason))
    wall = time.perf_counter() - wall
    n = len(candidates)
    print(
        f"full checks (IK + arm collision): {n} in {wall:.2f} s = {n / wall:.0f} checks/s on one core "
        f"({wall / n * 1e3:.2f} ms each); outcomes {dict(outcomes)}"
    )
    print(
        f"time per full check: IK {ik_s / n * 1e3:.3f} ms, collision {collision_s / n * 1e3:.3f} ms, "
        f"posing objects {pose_s / n * 1e3:.3f} ms, other {(wall - ik_s - collision_s - pose_s) / n * 1e3:.3f} ms"
    )
    print(f"numpy pre-checks: {numpy_per_candidate * 1e6:.2f} µs per candidate (batched, all states)")

    reference_rng = np.random.default_rng(1)
    sample = [checks[i] for i in np.random.default_rng(2).choice(n, size=min(args.reference, n), replace=False)]
    reference_feasible = missed = 0
    start = time.perf_counter()
    for instance, state, x, y, fast_reason in sample:
        world.set_objects(state, instance.size)
        reference = bp.reference_arm_check(world, x, y, len(state), reference_rng, restarts=args.restarts)
        if reference.reason is None:
            reference_feasible += 1
            missed += fast_reason is not None
    print(
        f"miss rate on {len(sample)} placements ({time.perf_counter() - start:.1f} s): {missed} of "
        f"{reference_feasible} reference-feasible placements rejected by the fast check "
        f"= {missed / max(reference_feasible, 1):.1%}"
    )


if __name__ == "__main__":
    main()
