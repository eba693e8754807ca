"""How fast the stow feasibility check is, and how often a uniform base reaches a placement (one core).

Prints: actions checked per second by ``step_many`` on uniform-sampler actions in random states
(every action, cheap rejections included, and the full IK + collision checks among them), the
time split between numpy pre-checks, IK, collision checks and posing the scene, the sampler's
own speed, and the share of uniformly sampled base poses that reach a front / middle / back
placement at each bin's centre in empty bins.

    python benchmarks/stow_checks.py [--states 20] [--per-state 40] [--bases 1000]
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np
from planning_states import random_states

from gandi_tasks import stow as st

ROWS = {"front": 0.045, "middle": 0.15, "back": 0.255}


def time_step_many(domain: st.Stow, batches) -> tuple[float, collections.Counter]:
    """Wall time of step_many over all batches, and the outcome counts."""
    outcomes: collections.Counter[str] = collections.Counter()
    start = time.perf_counter()
    for instance, state, actions in batches:
        outcomes.update(t.reason or "feasible" for t in domain.step_many(instance, state, actions))
    return time.perf_counter() - start, outcomes


def time_split(batches) -> dict[str, float]:
    """Seconds spent in numpy pre-checks, IK, collision checks and posing, re-running the checks piecewise."""
    world = st.stow_world()
    split = collections.Counter()
    for instance, state, actions in batches:
        t0 = time.perf_counter()
        reasons = st.numpy_rejection(
            actions, np.array(instance.obstacles).reshape(-1, 2), np.array(state, float).reshape(-1, 2)
        )
        split["numpy pre-checks"] += time.perf_counter() - t0
        for (x, y, base_x, base_y), reason in zip(actions, reasons):
            if reason is not None:
                continue
            t0 = time.perf_counter()
            world.pose_scene(instance.obstacles, state)
            split["posing the scene"] += time.perf_counter() - t0
            check = st.fast_arm_check(world, x, y, base_x, base_y)
            split["IK"] += check.ik_seconds
            split["collision"] += check.collision_seconds
            split["full checks"] += 1
    return dict(split)


def reachable_shares(n_bases: int, rng: np.random.Generator) -> dict[str, list[float]]:
    """Per row, per bin: share of uniform bases whose arm check passes at the bin-centre placement."""
    world = st.stow_world()
    world.pose_scene((), ())
    shares: dict[str, list[float]] = {}
    for row, y in ROWS.items():
        for x in st.BIN_CENTRES_X:
            bases = rng.uniform(st.BASE_LOW, st.BASE_HIGH, (n_bases, 2))
            ok = sum(st.fast_arm_check(world, x, y, bx, by).reason is None for bx, by in bases)
            shares.setdefault(row, []).append(ok / n_bases)
    return shares


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=20)
    parser.add_argument("--per-state", type=int, default=40, help="uniform-sampler actions checked per state")
    parser.add_argument("--bases", type=int, default=1000, help="uniform bases per placement for the reach shares")
    args = parser.parse_args()

    start = time.perf_counter()
    st.stow_world()
    print(f"world + seed table: {time.perf_counter() - start:.2f} s")
    domain = st.Stow()
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    states = random_states(domain, args.states, 20, rng)
    print(
        f"{len(states)} instances and random states: {time.perf_counter() - start:.1f} s, "
        f"placed objects {[len(s) for _, s in states]}"
    )

    sampler = domain.uniform_sampler()
    start = time.perf_counter()
    batches = [(inst, s, sampler.sample(domain.context(inst, s), args.per_state, rng)) for inst, s in states]
    sample_s = time.perf_counter() - start
    n = sum(len(a) for _, _, a in batches)
    print(
        f"uniform sampler: {n} actions in {sample_s:.2f} s = {n / sample_s:.0f} actions/s; "
        f"{sampler.searched} base searches, {sampler.exhausted} exhausted after {sampler.tries} tries"
    )

    wall, outcomes = time_step_many(domain, batches)
    split = time_split(batches)
    full = int(split.pop("full checks", 0))
    print(
        f"step_many: {n} actions in {wall:.2f} s = {n / wall:.0f} checked actions/s on one core; "
        f"outcomes {dict(outcomes)}"
    )
    arm_s = split["IK"] + split["collision"] + split["posing the scene"] if full else 0.0
    print(
        f"full checks (IK + collision) among them: {full}, {arm_s / max(full, 1) * 1e3:.2f} ms each "
        f"= {full / max(arm_s, 1e-9):.0f} full checks/s"
    )
    parts = ", ".join(f"{name} {seconds:.3f} s ({seconds / wall:.0%})" for name, seconds in split.items())
    print(f"time split: {parts}, other {wall - sum(split.values()):.3f} s")

    start = time.perf_counter()
    shares = reachable_shares(args.bases, rng)
    print(
        f"reachable share of {args.bases} uniform bases per placement, empty bins, bins left/middle/right "
        f"({time.perf_counter() - start:.1f} s):"
    )
    for row, values in shares.items():
        print(
            f"  {row:6s} (y = {ROWS[row]:.3f}): mean {np.mean(values):.1%}  ("
            + " / ".join(f"{v:.1%}" for v in values)
            + ")"
        )


if __name__ == "__main__":
    main()
