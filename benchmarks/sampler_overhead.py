"""What a learned sampler costs the planner: expansions per second with a trained generator
against the domain's uniform sampler, on the same instances in one run (one core), the share
of search time spent in the sampler, and the search seconds per solved instance, for several
buffer sizes (generated actions per context and refill, ``eval.sampler_buffer``) and
lookaheads (queued nodes whose actions are generated in the same network call,
``eval.sampler_lookahead``).

Any checkpoint of the domain works (the rates do not depend on how well it was trained): a
GAN's or CVAE's ``epoch_XXX.pt``, a flow's (``model.family=flow``) or a ``replay.pt``:

    python benchmarks/sampler_overhead.py outputs/runs/.../checkpoints/epoch_030.pt \
        domain=reconfiguration planner=bfs [--instances 20] [--buffers 3,12,48,256] [--lookaheads 0,16,64]

A ``sir.pt`` (``model=sir``; pass ``model=sir`` among the overrides so the domain conditions on the
state) is measured for each count of candidates per returned action (``--candidates``), of a
node's expansions scored in one call (``--expansions``, ``model.expansions_per_call``) and of
queued nodes scored with it (``--lookaheads``):

    python benchmarks/sampler_overhead.py <run>/checkpoints/sir.pt model=sir [--candidates 8,32] \
        [--expansions 1,4,8] [--lookaheads 0,16]

A sir.pt fit with ``model.feasibility=true`` is measured with its feasibility model and without
(the same ratio alone), each setting of the grid; so is a generator whose run saved a
``feasibility.pt`` beside its epochs (``--candidates`` then counts the generated candidates per
returned action, ``model.feasibility_candidates``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, cast

# isort: off
import gandi  # noqa: F401  (before numpy: numpy's BLAS then runs one thread, as runs do; gandi/__init__.py)
import numpy as np
import torch

# isort: on
from hydra import compose, initialize_config_dir

from gandi.config.schema import register_schema
from gandi.config.settings import RunSettings
from gandi.learn.generators.flow import FlowSampler
from gandi.learn.generators.generator import ActionGenerator, GeneratorSampler, buffered_planning_sampler
from gandi.learn.generators.replay import REPLAY_FILE, ReplaySampler
from gandi.learn.generators.weighted_draws import FEASIBILITY_CHECKPOINT, weighted_generator
from gandi.learn.options import GeneratorSettings, SIRSettings
from gandi.learn.ratio.resampling import SIR_CHECKPOINT, RatioScorer, resampling_planning_sampler
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.plan.domains import make_planning_domain
from gandi.plan.samplers import Sampler, domain_uniform_sampler
from gandi.plan.search import PlannerSettings

CONF = Path(__file__).resolve().parents[1] / "conf"


def load_generator(path: str) -> GeneratorSampler | FlowSampler | ReplaySampler:
    """The generator a checkpoint holds, of whichever family wrote it."""
    if Path(path).name == REPLAY_FILE:
        return ReplaySampler.from_checkpoint(path)
    if "flow_spec" in load_checkpoint(path, GENERATOR_FORMAT):
        return FlowSampler.from_checkpoint(path)
    return GeneratorSampler.from_checkpoint(path)


def measure(planner: PlannerSettings, domain, instances, make_sampler) -> dict[str, float]:
    """Total expansions, seconds and sampler seconds over one search per instance."""
    totals = {"expansions": 0.0, "seconds": 0.0, "sampler_seconds": 0.0, "solved": 0.0}
    for instance in instances:
        sampler: Sampler = make_sampler()
        result = planner.plan(domain, instance, sampler, np.random.default_rng([0, instance.seed]))
        stats = result.stats
        totals["solved"] += result.success
        totals["expansions"] += stats.expansions
        totals["seconds"] += stats.seconds
        totals["sampler_seconds"] += stats.sampler_seconds
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="an epoch_XXX.pt of a generator trained on the domain, or a sir.pt")
    parser.add_argument("overrides", nargs="+", help="Hydra overrides selecting the domain and planner")
    parser.add_argument("--instances", type=int, default=20)
    parser.add_argument("--buffers", default="3,12,48,256")
    parser.add_argument("--lookaheads", default="0,16,64", help="queued nodes batched into one network call")
    parser.add_argument(
        "--candidates", default="8,32", help="candidates per returned action: sir's uninformed, or P_hat's generated"
    )
    parser.add_argument("--feasibility-power", type=float, default=1.0, help="with a feasibility model: its beta")
    parser.add_argument(
        "--expansions",
        default="1,8,auto",
        help="sir.pt: a node's expansions scored in one call (auto: model.expansions_per_call=null)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)

    register_schema()  # the presets name the schema (gandi/config/schema.py)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=args.overrides)
    domain = make_planning_domain(cfg.domain)
    planner = RunSettings.from_config(cfg).planner
    instances = [domain.instance(s) for s in range(1_000_000, 1_000_000 + args.instances)]
    measure(planner, domain, instances[:2], lambda: domain_uniform_sampler(domain))  # warm the world's caches

    rows = [("uniform", measure(planner, domain, instances, lambda: domain_uniform_sampler(domain)))]
    if Path(args.checkpoint).name == SIR_CHECKPOINT:
        scorer = RatioScorer.from_checkpoint(args.checkpoint)
        feasibility = (False, True) if scorer.feasibility is not None else (False,)
        for m in (int(c) for c in args.candidates.split(",")):
            for r in (None if e == "auto" else int(e) for e in args.expansions.split(",")):
                for ahead in (int(a) for a in args.lookaheads.split(",")):
                    for feasible in feasibility:
                        options = SIRSettings(
                            candidates=m,
                            expansions_per_call=r,
                            feasibility=feasible,
                            feasibility_power=args.feasibility_power,
                        )

                        def make(options=options, ahead=ahead) -> Sampler:
                            return resampling_planning_sampler(domain, scorer, options, lookahead=ahead)

                        name = f"sir{'+P_hat' if feasible else ''}, M={m}, {r or 'auto'} expansions, lookahead {ahead}"
                        rows.append((name, measure(planner, domain, instances, make)))
    else:
        plain = load_generator(args.checkpoint)
        generators: list[tuple[str, ActionGenerator]] = [("learned", plain)]
        if (Path(args.checkpoint).parent / FEASIBILITY_CHECKPOINT).is_file():
            for m in (int(c) for c in args.candidates.split(",")):
                weighed = GeneratorSettings(True, args.feasibility_power, m)
                generators.append((f"learned+P_hat, M={m}", weighted_generator(cast(Any, plain), weighed)))
        for label, generator in generators:
            for size in (int(b) for b in args.buffers.split(",")):
                for ahead in (int(a) for a in args.lookaheads.split(",")):

                    def buffered(generator=generator, size=size, ahead=ahead) -> Sampler:
                        return buffered_planning_sampler(domain, generator, size, ahead)

                    name = f"{label}, buffer {size}, lookahead {ahead}"
                    rows.append((name, measure(planner, domain, instances, buffered)))
    base = rows[0][1]["expansions"] / rows[0][1]["seconds"]
    print(f"{domain.name}, policy {planner.policy}, k={planner.k}, {args.instances} instances, budget {planner.budget}")
    print(
        f"{'sampler':44s} {'expansions/s':>12s} {'vs uniform':>10s} {'sampler share':>13s} {'solved':>6s} "
        f"{'s per solved':>12s}"
    )
    for name, t in rows:
        rate = t["expansions"] / t["seconds"]
        per_solved = t["seconds"] / t["solved"] if t["solved"] else float("inf")
        print(
            f"{name:44s} {rate:12.0f} {rate / base:10.2f} {t['sampler_seconds'] / t['seconds']:13.1%} "
            f"{int(t['solved']):6d} {per_solved:12.3f}"
        )


if __name__ == "__main__":
    main()
