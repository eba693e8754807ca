"""What a uniform stow search costs in CPU time, and the arm checks per CPU second it sees.

Runs N uniform searches (the domain's own sampler: a uniform placement, then uniform bases until
one reaches) on instances ``--seed-start`` on, under the planner and budget conf/ composes for
``domain=stow`` (dfs, k = 3, 1800 sampled actions), the planner rng ``default_rng([0, seed])``
as the evaluation seeds it. The world, its seed table and the instances are made before any
search is timed. Per search it prints the CPU seconds (``time.process_time``: other processes
on the machine do not count), the arm checks (``Stow.arm_checks``, the sampler's base search
included: what a search is charged) and checks per CPU second of the whole search; then the
means. The searches are the same under any code that keeps them identical
(tests/domains/test_stow_replay.py), so the script run against an older tree prints the
before of the same searches:

    python benchmarks/stow_search_cost.py [--instances 10] [--seed-start 9000000] [--repeat 1]
    PYTHONPATH=<dir with gandi, gandi_tasks and gandi_conf of the old tree> python benchmarks/stow_search_cost.py
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import gandi_conf
from gandi.config.schema import register_schema
from gandi.plan.domains import make_planning_domain
from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import PlannerSettings
from gandi_tasks import stow as st

RUN_SEED = 0


def stow_planner_and_domain() -> tuple[PlannerSettings, st.Stow]:
    """The planner and the domain that ``domain=stow`` composes."""
    register_schema()
    with initialize_config_dir(config_dir=str(Path(gandi_conf.__file__).parent), version_base="1.3"):
        cfg = compose("config", overrides=["domain=stow"])
    planner = OmegaConf.to_container(cfg.planner, resolve=True)
    assert isinstance(planner, dict)
    domain = make_planning_domain(cfg.domain)
    assert isinstance(domain, st.Stow)
    return PlannerSettings.from_config(planner), domain


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=10)
    parser.add_argument("--seed-start", type=int, default=9_000_000)
    parser.add_argument("--repeat", type=int, default=1, help="run the same searches this many times (best CPU kept)")
    args = parser.parse_args()

    planner, domain = stow_planner_and_domain()
    print(f"code: {Path(st.__file__).resolve().parent}; planner {planner}")
    start = time.process_time()
    st.stow_world(domain.crowding)
    instances = [domain.instance(seed) for seed in range(args.seed_start, args.seed_start + args.instances)]
    print(f"world, seed table and {len(instances)} instances: {time.process_time() - start:.1f} CPU s")
    sampler = domain_uniform_sampler(domain)

    cpu = np.full(len(instances), np.inf)
    checks = np.zeros(len(instances), dtype=int)
    for _ in range(args.repeat):
        for i, instance in enumerate(instances):
            start = time.process_time()
            result = planner.plan(domain, instance, sampler, np.random.default_rng([RUN_SEED, instance.seed]))
            cpu[i] = min(cpu[i], time.process_time() - start)
            checks[i] = result.stats.checks
            if _ == args.repeat - 1:
                print(
                    f"  instance {instance.seed}: {'solved' if result.success else 'failed'} "
                    f"{result.stats.sampled_actions:5d} samples {checks[i]:5d} checks "
                    f"{cpu[i]:6.3f} CPU s {checks[i] / cpu[i]:7.0f} checks/s",
                    flush=True,
                )
    print(
        f"mean over {len(instances)} searches: {cpu.mean():.3f} CPU s per search, {checks.mean():.0f} checks, "
        f"{checks.sum() / cpu.sum():.0f} checks per CPU second of search ({cpu.sum():.2f} CPU s in all)"
    )


if __name__ == "__main__":
    main()
