"""Calibrating a domain's count budget: the uniform sampler's success rate at several budgets.

Every instance is planned once with the largest budget and the sampled-action count S at the
goal is recorded. A count-budgeted search is a prefix of a longer one with the same rng, and a
budget b allows an expansion while fewer than b actions were sampled, so the search with
budget b succeeds iff S - k < b: the success rate at every smaller budget follows from the
same searches (``gandi.diagnose.success_by_budget``; ``python -m gandi.diagnose`` reports the
same with the dead-end anatomy). Prints, per budget, successes with a 95% Wilson interval and
n_off/n_on pooled over the successful trees (a tree that reaches the goal within a budget is the
same tree under any larger one), the mean seconds per search, and the time to make an instance.
Seeds are the evaluation's (``eval.seed_start``), so the numbers describe the instances the
final evaluation uses.

    python benchmarks/budget_calibration.py domain=stow --budgets 100,200,300,500,1000 --instances 100
    python benchmarks/budget_calibration.py domain=reconfiguration planner=bfs --budgets 200,400,600
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

from gandi.config.schema import register_schema
from gandi.diagnose.anatomy import success_by_budget
from gandi.plan.domains import make_planning_domain
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, search

CONF = Path(__file__).resolve().parents[1] / "conf"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "overrides", nargs="+", help="Hydra overrides selecting the domain and planner, e.g. domain=stow"
    )
    parser.add_argument("--budgets", default="100,300,1000", help="comma-separated max_samples budgets")
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--seed-start", type=int, default=1_000_000)
    parser.add_argument("--run-seed", type=int, default=0, help="the planner rng's run seed (cfg.seed)")
    args = parser.parse_args()
    budgets = sorted(int(b) for b in args.budgets.split(","))

    register_schema()  # the presets name the schema (gandi/config/schema.py)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=args.overrides)
    domain = make_planning_domain(cfg.domain)
    sampler = domain_uniform_sampler(domain)
    p = cfg.planner
    samples_to_goal, instance_seconds, search_seconds = [], [], []
    on_off: list[tuple[int, int]] = []  # per instance: (n_on, n_off) of its tree if it succeeded
    start = time.perf_counter()
    for i, seed in enumerate(range(args.seed_start, args.seed_start + args.instances)):
        t0 = time.perf_counter()
        instance = domain.instance(seed)
        instance_seconds.append(time.perf_counter() - t0)
        result = search(
            domain,
            instance,
            sampler,
            np.random.default_rng([args.run_seed, seed]),
            k=int(p.k),
            policy=p.policy,
            budget=Budget(max_samples=budgets[-1]),
            reconsider=bool(p.reconsider),
            reconsider_penalty=float(p.reconsider_penalty),
        )
        samples_to_goal.append(result.stats.sampled_actions if result.success else None)
        on_off.append((len(result.path) - 1, len(result.nodes) - len(result.path)) if result.success else (0, 0))
        search_seconds.append(result.stats.seconds)
        if (i + 1) % 10 == 0:
            print(
                f"  {i + 1}/{args.instances} instances, {sum(s is not None for s in samples_to_goal)} solved, "
                f"{(i + 1) / (time.perf_counter() - start):.2f} instances/s",
                flush=True,
            )

    print(f"\n{domain.name}, policy {p.policy}, k={p.k}, {args.instances} instances from seed {args.seed_start}")
    print(f"instance generation: {np.mean(instance_seconds):.2f} s mean, {np.max(instance_seconds):.2f} s max")
    print(f"{'max_samples':>11s} {'solved':>7s} {'rate':>5s}  95% CI        n_off/n_on")
    k = int(p.k)
    for row in success_by_budget(samples_to_goal, budgets, k):
        solved = [i for i, s in enumerate(samples_to_goal) if s is not None and s - k < row["max_samples"]]
        n_on, n_off = sum(on_off[i][0] for i in solved), sum(on_off[i][1] for i in solved)
        ratio = f"{n_off / n_on:.2f}" if n_on else "-"
        print(
            f"{row['max_samples']:11d} {row['successes']:7d} {row['rate']:5.2f}  "
            f"[{row['ci95_low']:.2f}, {row['ci95_high']:.2f}]  {ratio}"
        )
    print(f"mean seconds per search at {budgets[-1]}: {np.mean(search_seconds):.2f}")


if __name__ == "__main__":
    main()
