"""Planner throughput and the IK methods side by side (one core): for each domain, uniform-sampler
searches under each IK method (``domain.ik``: pybullet's seeded IK, panda_py's analytic IK) on
the same instances and planner seeds, then both methods replayed on the same placements.

Per domain and method, from the searches: sampled actions decided per second, full
feasibility checks (IK + arm collision: the domain's ``fast_arm_check``, stow's sampler's base
search included) per second of search and per second spent inside the checks, expansions per
second. From the replay, on the placements the pybullet searches checked (fixed seeds): full
checks/s of each method on exactly those placements, and the miss rate against the reference:
a placement is reference-feasible when either fast check passes or 100 random restarts of
pybullet's IK (four rounds each, both orientations) find a collision-free grasp; a miss is a
reference-feasible placement the method rejects. The restarts run on a fixed-seed sample of
the placements both fast checks reject (``replay``).

Instances are generated with the pybullet method, so both methods search the same instances
(an analytic domain config generates its own; they may differ where greedy packing's checks do).
``--profile`` adds the share of bin packing search time in IK, collision checks, the numpy
pre-checks, the sampler and the queue (cProfile, which slows Python-heavy parts more than
pybullet's C calls: read the split as approximate).

    python benchmarks/planner_throughput.py [--domain bin_packing|stow|reconfiguration|all]
        [--instances N] [--max-samples N] [--reference 200] [--restarts 100] [--replay 100000] [--wide] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import inspect
import os
import pstats
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings
from gandi_tasks import bin_packing as bp
from gandi_tasks import pybullet_world as pw
from gandi_tasks import reconfiguration as rc
from gandi_tasks import stow as st
from gandi_tasks.side_grasp import IK_METHODS, ArmCheck

SEED_START = 1_000_000

# (label, module file suffix, function name) whose cumulative time makes up the split
PARTS = [
    ("IK (seeded rounds)", "side_grasp.py", "solve_grasp"),
    ("IK (analytic)", "side_grasp.py", "analytic_solutions"),
    ("arm collision checks", "bin_packing.py", "arm_collides"),
    ("posing placed objects", "bin_packing.py", "set_objects"),
    ("numpy pre-checks", "bin_packing.py", "numpy_rejection"),
    ("sampler", "samplers.py", "sample"),
    ("queue (heap push/pop)", "~", "<built-in method _heapq.heappush>"),
    ("queue (heap push/pop)", "~", "<built-in method _heapq.heappop>"),
]


@dataclass
class DomainBench:
    """How to build, search and replay one domain's full checks."""

    name: str
    module: Any  # the tasks module whose fast_arm_check the searches call
    make: Callable[[str], Any]  # ik -> domain
    planner: PlannerSettings
    world: Callable[[], Any]
    scene: Callable[[Any], Any]  # world -> what is posed now (recorded with each check)
    pose: Callable[[Any, Any], None]  # world, scene -> pose it again
    collides: Callable[[Any, tuple], Callable[[], bool]]  # world, check args -> the check's collision test


def bin_packing_bench(wide: bool, max_samples: int | None) -> DomainBench:
    # the domain configs' planners: backtracking dfs (penalty 0.5), the strict dfs for the wide bin
    planner = (
        PlannerSettings("dfs_strict", 3, True, 0.0, Budget(max_samples=max_samples or 35))
        if wide
        else PlannerSettings("dfs", 3, True, 0.5, Budget(max_samples=max_samples or 2000))
    )
    make = (lambda ik: bp.BinPacking.wide(ik=ik)) if wide else (lambda ik: bp.BinPacking(ik=ik))
    geometry = make("pybullet").geometry

    def pose(world, scene):
        world.set_objects(*scene)

    return DomainBench(
        "bin_packing_wide" if wide else "bin_packing",
        bp,
        make,
        planner,
        lambda: bp.bin_world(geometry),
        lambda w: (w.posed_state, w.object_size),
        pose,
        lambda w, args: lambda: w.arm_collides(args[2]),
    )


def stow_bench(max_samples: int | None) -> DomainBench:
    def collides(world, args):
        world.set_base(args[2], args[3])
        return world.arm_collides

    return DomainBench(
        "stow",
        st,
        lambda ik: st.Stow(ik=ik),
        PlannerSettings("dfs", 3, True, 0.5, Budget(max_samples=max_samples or 1800)),
        st.stow_world,
        lambda w: w.posed_scene,
        lambda w, scene: w.pose_scene(*scene),
        collides,
    )


def reconfiguration_bench(max_samples: int | None) -> DomainBench:
    return DomainBench(
        "reconfiguration",
        rc,
        lambda ik: rc.Reconfiguration(ik=ik),
        PlannerSettings("bfs", 3, True, 1.0, Budget(max_samples=max_samples or 400)),
        rc.reconfiguration_world,
        lambda w: w.posed,
        lambda w, scene: w.pose_scene(*scene),
        lambda w, args: lambda: w.arm_collides(args[2]),
    )


def run_searches(bench: DomainBench, ik: str, instances: list, record: bool) -> dict[str, Any]:
    """Uniform-sampler searches under ``ik``, fast_arm_check counted and timed (and recorded)."""
    domain = bench.make(ik)
    original = bench.module.fast_arm_check
    signature = inspect.signature(original)
    calls: list[tuple] = []
    inside = [0.0, 0]

    def counted(world, *args, **kwargs):
        start = time.perf_counter()
        result = original(world, *args, **kwargs)
        inside[0] += time.perf_counter() - start
        inside[1] += 1
        if record:  # the check's arguments after the world, in order, without ik
            bound = signature.bind(world, *args, **kwargs).arguments
            calls.append((bench.scene(world), tuple(v for k, v in list(bound.items())[1:] if k != "ik")))
        return result

    if bench.name == "reconfiguration":  # pick checks are cached per state: a new search starts cold
        bench.world().pick_cache.clear()
    bench.module.fast_arm_check = counted
    try:
        start = time.perf_counter()
        results = [
            bench.planner.plan(domain, inst, domain_uniform_sampler(domain), np.random.default_rng([0, inst.seed]))
            for inst in instances
        ]
        seconds = time.perf_counter() - start
    finally:
        bench.module.fast_arm_check = original
    return {
        "solved": sum(r.success for r in results),
        "seconds": seconds,
        "samples": sum(r.stats.sampled_actions for r in results),
        "expansions": sum(r.stats.expansions for r in results),
        "checks": inside[1],
        "check_seconds": inside[0],
        "calls": calls,
    }


def replay(bench: DomainBench, calls: list[tuple], limit: int, reference: int, restarts: int) -> dict[str, Any]:
    """Both methods on the same recorded placements: checks/s, and misses against the reference.

    A placement one method passes is feasible (a collision-free grasp within tolerance), so a
    miss of one method is either a placement only the other passed (counted exactly, over all
    replayed placements) or one both rejected that the restarts find feasible (estimated from
    the restarts on a fixed-seed sample of ``reference`` of those, the same for both methods)."""
    world = bench.world()
    rng = np.random.default_rng(2)
    chosen = calls if len(calls) <= limit else [calls[i] for i in np.sort(rng.choice(len(calls), limit, False))]
    passed: dict[str, np.ndarray] = {}
    rates: dict[str, float] = {}
    for ik in IK_METHODS:
        ok, seconds = [], 0.0
        for scene, args in chosen:
            bench.pose(world, scene)
            start = time.perf_counter()
            check = bench.module.fast_arm_check(world, *args, ik=ik)
            seconds += time.perf_counter() - start
            ok.append(check.reason is None)
        passed[ik], rates[ik] = np.array(ok), len(chosen) / seconds
    either = np.any(list(passed.values()), axis=0)
    both_rejected = np.flatnonzero(~either)
    sample = np.sort(np.random.default_rng(3).choice(both_rejected, min(reference, len(both_rejected)), False))
    reference_rng = np.random.default_rng(1)
    found = 0
    start = time.perf_counter()
    for i in sample:
        scene, args = chosen[i]
        bench.pose(world, scene)
        slow = world.reference_check(
            args[0], args[1], ArmCheck("no_ik"), bench.collides(world, args), reference_rng, restarts
        )
        found += slow.reason is None
    both_missed = found / max(len(sample), 1) * len(both_rejected)
    feasible = int(either.sum()) + both_missed
    only_other = {ik: int(np.sum(either & ~ok)) for ik, ok in passed.items()}
    return {
        "replayed": len(chosen),
        "rates": rates,
        "passed": {ik: int(ok.sum()) for ik, ok in passed.items()},
        "only_other": only_other,
        "both_rejected": len(both_rejected),
        "sampled": len(sample),
        "found": found,
        "both_missed": both_missed,
        "feasible": feasible,
        "miss_rate": {ik: (only_other[ik] + both_missed) / max(feasible, 1) for ik in IK_METHODS},
        "reference_seconds": time.perf_counter() - start,
    }


def profile_split(bench: DomainBench, ik: str, instances: list) -> None:
    domain = bench.make(ik)
    profiler = cProfile.Profile()
    profiler.enable()
    for inst in instances:
        bench.planner.plan(domain, inst, domain_uniform_sampler(domain), np.random.default_rng([0, inst.seed]))
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "search")
    shares: dict[str, float] = {}
    for label, file_suffix, name in PARTS:
        for (path, _, func), v in stats.items():
            if func == name and (file_suffix == "~" or path.endswith(file_suffix)):
                shares[label] = shares.get(label, 0.0) + v[3]
    print(
        f"  share of search time, ik={ik} (cProfile): "
        + ", ".join(f"{label} {100 * t / total:.1f}%" for label, t in shares.items())
        + f", everything else {100 * (1 - sum(shares.values()) / total):.1f}%"
    )


def bench_domain(bench: DomainBench, n_instances: int, args: argparse.Namespace) -> dict[str, Any]:
    start = time.perf_counter()
    bench.world()
    print(f"\n== {bench.name}: world + IK seed table {time.perf_counter() - start:.2f} s (once per process)")
    domain = bench.make("pybullet")
    start = time.perf_counter()
    instances = [domain.instance(SEED_START + i) for i in range(n_instances)]
    print(
        f"{n_instances} instances (pybullet IK): {(time.perf_counter() - start) / n_instances:.2f} s each; "
        f"planner {bench.planner.policy}, k={bench.planner.k}, penalty {bench.planner.reconsider_penalty}, "
        f"budget {bench.planner.budget.max_samples} samples, uniform sampler"
    )
    searches = {ik: run_searches(bench, ik, instances, record=ik == "pybullet") for ik in IK_METHODS}
    print(
        f"  {'ik':9s} {'solved':>6s} {'search s':>8s} {'samples/s':>9s} {'checks':>7s} "
        f"{'checks/s in search':>18s} {'checks/s in checks':>18s} {'expansions/s':>12s}"
    )
    for ik, r in searches.items():
        print(
            f"  {ik:9s} {r['solved']:6d} {r['seconds']:8.2f} {r['samples'] / r['seconds']:9.0f} {r['checks']:7d} "
            f"{r['checks'] / r['seconds']:18.0f} {r['checks'] / max(r['check_seconds'], 1e-9):18.0f} "
            f"{r['expansions'] / r['seconds']:12.0f}"
        )
    same = replay(bench, searches["pybullet"]["calls"], args.replay, args.reference, args.restarts)
    print(f"  the same {same['replayed']} placements (checked by the pybullet searches), both methods:")
    for ik in IK_METHODS:
        print(
            f"    {ik:9s} {same['rates'][ik]:6.0f} full checks/s, {same['passed'][ik]} passed; misses "
            f"{same['only_other'][ik]} (only the other passed) + {same['both_missed']:.1f} (both rejected) "
            f"of {same['feasible']:.1f} reference-feasible = {same['miss_rate'][ik]:.1%}"
        )
    print(
        f"    (both rejected {same['both_rejected']}: {args.restarts} pybullet restarts on {same['sampled']} of them "
        f"found {same['found']} feasible, {same['reference_seconds']:.1f} s)"
    )
    if args.profile and bench.module is bp:  # PARTS names bin packing's functions
        for ik in IK_METHODS:
            profile_split(bench, ik, instances)
    return {"searches": searches, "same": same}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="all", choices=["bin_packing", "stow", "reconfiguration", "all"])
    parser.add_argument(
        "--instances",
        type=int,
        default=None,
        help="instances per domain (default: 30 bin packing, 6 stow, 20 reconfiguration)",
    )
    parser.add_argument("--max-samples", type=int, default=None, help="default: each domain config's budget")
    parser.add_argument(
        "--reference", type=int, default=200, help="placements both fast checks reject that the restarts try"
    )
    parser.add_argument("--restarts", type=int, default=100, help="random restarts of the reference IK")
    parser.add_argument("--replay", type=int, default=100_000, help="at most this many recorded placements replayed")
    parser.add_argument("--wide", action="store_true", help="bin packing in the paper's 1 m bin (BinPacking.wide())")
    parser.add_argument("--profile", action="store_true", help="the time split of the searches (cProfile)")
    args = parser.parse_args()
    pw.analytic_ik_module()  # imported before any timing
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    benches = {
        "bin_packing": (bin_packing_bench(args.wide, args.max_samples), 30),
        "stow": (stow_bench(args.max_samples), 6),
        "reconfiguration": (reconfiguration_bench(args.max_samples), 20),
    }
    names = list(benches) if args.domain == "all" else [args.domain]
    summary = {}
    for name in names:
        bench, n = benches[name]
        summary[bench.name] = bench_domain(bench, args.instances or n, args)
    print(
        f"\nsummary (load average after: {os.getloadavg()[0]:.2f}): full checks/s in search (per second "
        f"spent in checks), full checks/s on the same placements, miss rate against the reference"
    )
    for name, s in summary.items():
        row = []
        for ik in IK_METHODS:
            r, same = s["searches"][ik], s["same"]
            row.append(
                f"{ik} {r['checks'] / r['seconds']:.0f} ({r['checks'] / max(r['check_seconds'], 1e-9):.0f}), "
                f"replayed {same['rates'][ik]:.0f}, misses {same['miss_rate'][ik]:.1%}"
            )
        print(f"  {name:16s} " + "; ".join(row))


if __name__ == "__main__":
    main()
