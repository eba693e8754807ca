"""How fast the reconfiguration checks are, how much of the bin the arm reaches, and what count
budget gives the uniform sampler (BFS, k = 3) a middling success rate (one core).

Prints: the world and seed-table build time; the share of the empty bin with a collision-free
side grasp (seed table cells, the fast check and the slow reference check on a grid between the
table's points) and of the back edge with a target configuration; the instance generation
time; moves checked per second by ``step_many`` on uniform-sampler actions in random states
(caches cold, as for a freshly expanded node) and the outcome counts; goal tests per second
on states never tested before, and on cached ones; and, over ``--instances`` seeded instances,
the uniform sampler's success rate at several ``max_samples`` budgets with 95% Wilson
intervals, seconds, expansions and plan lengths per search (seconds at a smaller budget are
estimated by scaling each search's time by the share of its samples the budget allows).

A count-budgeted search is a prefix of a longer one with the same rng: a search that reaches
the goal after S sampled actions succeeds with budget b iff S - k < b, so one search per
instance at the largest budget gives the rate at every budget.

    python benchmarks/reconfiguration_checks.py [--instances 40] [--budgets 100,200,300,400,600,1000,2000]
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from gandi.core.stats import wilson_interval
from gandi.plan.search import Budget, search
from gandi_tasks import reconfiguration as rc

SEED_START = 1_000_000
K = 3


def random_walk_states(
    domain: rc.Reconfiguration,
    instances: list[rc.ReconfigurationInstance],
    max_moves: int,
    rng: np.random.Generator,
    batch: int = 20,
) -> list[tuple[rc.ReconfigurationInstance, rc.State]]:
    """(instance, state) pairs, each state reached by 0..max_moves random feasible moves."""
    sampler = domain.uniform_sampler()
    pairs = []
    for instance in instances:
        state = domain.initial_state(instance)
        for _ in range(rng.integers(0, max_moves + 1)):
            feasible = [
                t.state for t in domain.step_many(instance, state, sampler.sample(None, batch, rng)) if t.feasible
            ]
            if not feasible:
                break
            state = feasible[0]
        pairs.append((instance, state))
    return pairs


def reach_shares(restarts: int, rng: np.random.Generator) -> None:
    """Share of the empty bin (and of the back edge) with a collision-free side grasp."""
    world = rc.reconfiguration_world()
    table_share = np.mean([bool(seeds) for seeds in world.seed_table.values()])
    xs, ys = rc.seed_grid_axes()
    points = [(x, y) for x in (xs[:-1] + xs[1:]) / 2 for y in (ys[:-1] + ys[1:]) / 2]
    world.pose_scene((), None)
    start = time.perf_counter()
    fast = [rc.fast_arm_check(world, x, y, None).reason for x, y in points]
    fast_s = time.perf_counter() - start
    reference = (
        [
            None if r is None else rc.reference_arm_check(world, x, y, None, rng, restarts).reason
            for (x, y), r in zip(points, fast)
        ]
        if restarts
        else fast
    )
    left = [x < 0 for x, _ in points]
    print(
        f"empty bin, share with a collision-free side grasp: seed-table cells {table_share:.1%}; "
        f"{len(points)} points between them: fast check {np.mean([r is None for r in fast]):.1%} "
        f"({fast_s / len(points) * 1e3:.2f} ms each), reference ({restarts} restarts) "
        f"{np.mean([r is None for r in reference]):.1%}"
    )
    for side, name in ((True, "left half"), (False, "right half")):
        failures = collections.Counter(r for r, on_left in zip(reference, left) if on_left == side and r is not None)
        print(f"  reference failures, {name}: {dict(failures)}")
    edge = np.linspace(rc.REGION_LOW[0] + rc.TARGET_SIZE / 2, rc.REGION_HIGH[0] - rc.TARGET_SIZE / 2, 64)
    reachable = [float(x) for x in edge if rc.target_configs(world, (float(x), rc.TARGET_Y))]
    print(
        f"back edge: {len(reachable) / len(edge):.1%} of target x have a stored configuration "
        f"(x in [{min(reachable):.3f}, {max(reachable):.3f}])"
    )


def clear_caches() -> None:
    world = rc.reconfiguration_world()
    world.blocking_cache.clear()
    world.pick_cache.clear()


def time_checks(domain: rc.Reconfiguration, pairs, per_state: int, rng: np.random.Generator) -> None:
    sampler = domain.uniform_sampler()
    batches = [(inst, s, sampler.sample(domain.context(inst, s), per_state, rng)) for inst, s in pairs]
    clear_caches()
    outcomes: collections.Counter[str] = collections.Counter()
    start = time.perf_counter()
    for instance, state, actions in batches:
        outcomes.update(t.reason or "feasible" for t in domain.step_many(instance, state, actions))
    wall = time.perf_counter() - start
    n = sum(len(a) for _, _, a in batches)
    print(
        f"step_many: {n} uniform moves in {wall:.2f} s = {n / wall:.0f} checked actions/s (caches cold); "
        f"outcomes {dict(outcomes.most_common())}"
    )
    k_batches = [(inst, s, a[i : i + K]) for inst, s, a in batches for i in range(0, len(a), K)]
    clear_caches()
    start = time.perf_counter()
    for instance, state, actions in k_batches:
        domain.step_many(instance, state, actions)
    wall = time.perf_counter() - start
    print(f"step_many in batches of k={K}, pick checks cached per state: {n / wall:.0f} checked actions/s")


def time_goal_tests(domain: rc.Reconfiguration, pairs, rng: np.random.Generator) -> None:
    """Goal tests on distinct states never tested before (children of the random states), then cached."""
    sampler = domain.uniform_sampler()
    states = [
        (inst, t.state)
        for inst, s in pairs
        for t in domain.step_many(inst, s, sampler.sample(None, 30, rng))
        if t.feasible
    ]
    clear_caches()
    start = time.perf_counter()
    goals = sum(domain.is_goal(inst, s) for inst, s in states)
    cold = time.perf_counter() - start
    start = time.perf_counter()
    for inst, s in states:
        domain.is_goal(inst, s)
    warm = time.perf_counter() - start
    print(
        f"is_goal: {len(states)} new states ({goals} goals): {len(states) / cold:.0f} goal tests/s uncached "
        f"({cold / len(states) * 1e6:.0f} us each, heuristic included), {len(states) / warm:.0f}/s cached"
    )


def calibrate(domain: rc.Reconfiguration, instances: list[rc.ReconfigurationInstance], budgets: list[int]) -> None:
    samples_to_goal, seconds, expansions, depths = [], [], [], []
    for instance in instances:
        result = search(
            domain,
            instance,
            domain.uniform_sampler(),
            np.random.default_rng([0, instance.seed]),
            k=K,
            policy="bfs",
            budget=Budget(max_samples=budgets[-1]),
        )
        samples_to_goal.append(result.stats.sampled_actions if result.success else None)
        seconds.append(result.stats.seconds)
        expansions.append(result.stats.expansions)
        if result.success:
            depths.append(result.nodes[result.goal].depth)
    n = len(instances)
    h0 = collections.Counter(int(domain.heuristic(i, i.obstacles)) for i in instances)
    print(
        f"uniform sampler, BFS, k={K}, {n} instances from seed {instances[0].seed}, "
        f"initial blockers {dict(sorted(h0.items()))}:"
    )
    print(f"  {'max_samples':>11s} {'solved':>6s} {'rate':>5s}  95% CI          s/search  (mean over the instances)")
    for b in budgets:
        solved = [s is not None and s - K < b for s in samples_to_goal]
        low, high = wilson_interval(sum(solved), n)
        capped = [
            min(t, t * b / s_used)
            for t, s_used in zip(seconds, [s if s is not None else budgets[-1] for s in samples_to_goal])
        ]
        print(f"  {b:11d} {sum(solved):6d} {sum(solved) / n:5.2f}  [{low:.2f}, {high:.2f}]  ~{np.mean(capped):.2f}")
    print(
        f"  at {budgets[-1]}: {np.mean(seconds):.2f} s/search mean ({np.max(seconds):.2f} max), "
        f"expansions mean {np.mean(expansions):.0f}, plan length of solved: mean {np.mean(depths):.1f}, "
        f"min {min(depths)}, max {max(depths)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=40)
    parser.add_argument("--budgets", default="100,200,300,400,600,1000,2000")
    parser.add_argument("--per-state", type=int, default=30, help="uniform moves checked per random state")
    parser.add_argument("--restarts", type=int, default=100, help="reference-check restarts per point (0: skip)")
    parser.add_argument("--min-blockers", type=int, default=rc.MIN_BLOCKERS)
    args = parser.parse_args()
    budgets = sorted(int(b) for b in args.budgets.split(","))
    rng = np.random.default_rng(0)

    start = time.perf_counter()
    rc.reconfiguration_world()
    print(f"world + seed table: {time.perf_counter() - start:.2f} s")
    reach_shares(args.restarts, rng)

    domain = rc.Reconfiguration(min_blockers=args.min_blockers)
    times, instances = [], []
    for seed in range(SEED_START, SEED_START + args.instances):
        start = time.perf_counter()
        instances.append(domain.instance(seed))
        times.append(time.perf_counter() - start)
    print(
        f"instance generation (min_blockers={domain.min_blockers}): {np.mean(times):.3f} s mean, "
        f"{np.median(times):.3f} s median, {np.max(times):.3f} s max"
    )

    pairs = random_walk_states(domain, instances, 4, rng)
    time_checks(domain, pairs, args.per_state, rng)
    time_goal_tests(domain, pairs, rng)
    calibrate(domain, instances, budgets)


if __name__ == "__main__":
    main()
