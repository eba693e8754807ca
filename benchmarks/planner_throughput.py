"""Planner throughput on bin packing (one core): sampled actions decided per second, full
pybullet feasibility checks (IK + arm collision) per second, expansions per second, and the
share of search time spent in IK, collision checks, numpy pre-checks, the sampler and the queue.

Rates come from a plain run; the time split from a second run under cProfile (which slows
Python-heavy parts more than pybullet's C calls, so read the split as approximate).

    python benchmarks/planner_throughput.py [--instances 30] [--max-samples 300] [--wide]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from gandi.data import ActionScaler
from gandi.samplers import UniformSampler
from gandi.search import Budget, PlannerSettings
from tasks import bin_packing as bp

# (label, module file suffix, function name) whose cumulative time makes up the split
PARTS = [
    ("IK (seeded rounds)", "side_grasp.py", "solve_grasp"),
    ("arm collision checks", "bin_packing.py", "arm_collides"),
    ("posing placed objects", "bin_packing.py", "set_objects"),
    ("numpy pre-checks", "bin_packing.py", "numpy_rejection"),
    ("sampler", "samplers.py", "sample"),
    ("queue (heap push/pop)", "~", "<built-in method _heapq.heappush>"),
    ("queue (heap push/pop)", "~", "<built-in method _heapq.heappop>"),
]


def run(domain, instances, planner: PlannerSettings, seed=0):
    sampler = UniformSampler(ActionScaler(domain.action_low, domain.action_high))
    return [planner.plan(domain, inst, sampler, np.random.default_rng([seed, inst.seed])) for inst in instances]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--instances", type=int, default=30)
    parser.add_argument("--max-samples", type=int, default=2000, help="the default layout's calibrated budget")
    parser.add_argument("--wide", action="store_true", help="the paper's 1 m wide bin (BinPacking.wide())")
    args = parser.parse_args()
    domain = bp.BinPacking.wide() if args.wide else bp.BinPacking()
    t = time.perf_counter()
    bp.bin_world(domain.geometry)
    print(f"world + IK seed table ({domain.geometry}): {time.perf_counter() - t:.2f} s (once per process)")
    t = time.perf_counter()
    instances = [domain.instance(1_000_000 + i) for i in range(args.instances)]
    print(f"instance generation (greedy solvability check): {1e3 * (time.perf_counter() - t) / len(instances):.0f} ms each")
    # the domain configs' planners: backtracking dfs (penalty 0.5) by default, the strict dfs for the wide bin
    planner = PlannerSettings("dfs_strict", 3, True, 0.0, Budget(max_samples=args.max_samples)) if args.wide else \
        PlannerSettings("dfs", 3, True, 0.5, Budget(max_samples=args.max_samples))

    calls = {"n": 0}
    original = bp.fast_arm_check

    def counted(*a, **kw):
        calls["n"] += 1
        return original(*a, **kw)

    bp.fast_arm_check = counted
    t = time.perf_counter()
    results = run(domain, instances, planner)
    seconds = time.perf_counter() - t
    bp.fast_arm_check = original
    samples = sum(r.stats.sampled_actions for r in results)
    expansions = sum(r.stats.expansions for r in results)
    print(f"\n{len(results)} searches, uniform sampler, {planner.policy} (penalty {planner.reconsider_penalty}), k=3, "
          f"budget {args.max_samples} samples: "
          f"{sum(r.success for r in results)} solved, {seconds:.2f} s")
    print(f"  sampled actions decided: {samples / seconds:8.0f} /s")
    print(f"  full feasibility checks: {calls['n'] / seconds:8.0f} /s  ({calls['n']} checks; the rest were "
          f"rejected by numpy pre-checks)")
    print(f"  expansions:              {expansions / seconds:8.0f} /s")

    profiler = cProfile.Profile()
    profiler.enable()
    run(domain, instances, planner)
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "search")
    shares: dict[str, float] = {}
    for label, file_suffix, name in PARTS:
        for (path, _, func), v in stats.items():
            if func == name and (file_suffix == "~" or path.endswith(file_suffix)):
                shares[label] = shares.get(label, 0.0) + v[3]
    print("\n  share of search time (cProfile):")
    for label, t in shares.items():
        print(f"    {label:26s} {100 * t / total:5.1f}%")
    print(f"    {'everything else':26s} {100 * (1 - sum(shares.values()) / total):5.1f}%")


if __name__ == "__main__":
    main()
