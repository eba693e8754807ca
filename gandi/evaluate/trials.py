"""Evaluating samplers by planning: trials, the paper's checkpoint selection, success rates.

A trial plans one instance (seed s) with a sampler and a planner rng seeded by (run seed, s),
and a fresh sampler buffer, so its outcome under a count budget depends on nothing else: the
trials can run in any order, in any number of worker processes, with identical results.
Workers are spawned processes, each with its own pybullet world, domain and samplers.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import signal
from collections import Counter
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from gandi.config.settings import RunSettings
from gandi.core.progress import Progress
from gandi.core.rng import Streams
from gandi.core.stats import wilson_interval
from gandi.learn.options import ModelOptions
from gandi.learn.registry import model_spec
from gandi.plan.anytime import success_by_budget
from gandi.plan.domains import make_planning_domain
from gandi.plan.instances import InstanceStore
from gandi.plan.samplers import Sampler, domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings, SearchResult

log = logging.getLogger(__name__)

UNIFORM = "uniform"  # sampler spec for the uniform sampler; any other spec is a checkpoint path


@dataclass(frozen=True)
class Trial:
    seed: int
    success: bool
    seconds: float
    expansions: int
    sampled_actions: int
    no_progress: int = 0
    sampled_by_depth: Mapping[int, int] = field(default_factory=dict)  # depth -> actions sampled there
    feasible_by_depth: Mapping[int, int] = field(default_factory=dict)  # depth -> feasible ones among them
    checks: int = 0  # arm checks (IK + collision), the sampler's included
    needed: Mapping[str, int] = field(default_factory=dict)  # on success: the least count budget per unit
    repeat: int = 0  # which of the instance's planner streams (``eval.planner_seeds``)
    cpu_seconds: float = 0.0  # the searching thread's CPU time (``seconds`` is the wall clock's)
    stop: str = ""  # what ended the search (``SearchStats.stop``)
    order: int | None = None  # in an interleaved pair (``TrialRunner.run_pairs``): 0 ran first, 1 second

    @classmethod
    def from_search(cls, seed: int, result: SearchResult, repeat: int = 0) -> Trial:
        s = result.stats
        return cls(
            seed,
            result.success,
            s.seconds,
            s.expansions,
            s.sampled_actions,
            s.no_progress,
            dict(s.sampled_by_depth),
            dict(s.feasible_by_depth),
            s.checks,
            dict(s.needed),
            repeat,
            s.cpu_seconds,
            s.stop,
        )


@dataclass(frozen=True)
class TrialSetup:
    """What all trials of a runner share, as plain values (it travels to worker processes)."""

    domain_cfg: Mapping[str, Any]
    planner: PlannerSettings
    run_seed: int
    instance_dir: str | None = None  # the instance cache (gandi.plan.instances), or None
    sampler_buffer: int = 256  # generated actions per context and refill (BufferedSampler)
    sampler_lookahead: int = 0  # queued nodes whose buffers one network call fills (BufferedSampler)
    model: str = "gandi"  # the registry entry (gandi.learn.registry) that loads a checkpoint spec's sampler
    uniform_mix: float = 0.0  # share of a learned sampler's actions drawn by the uninformed sampler
    model_options: ModelOptions | None = None  # the model's own settings (LearnSettings.options: sir's candidates, ...)
    threads: int = 1  # torch's intra-op threads in a worker, as the run's (so a search's CPU time is its thread's)

    @classmethod
    def for_run(cls, run: RunSettings, planner: PlannerSettings, instance_dir: str | Path | None) -> TrialSetup:
        return cls(
            run.domain,
            planner,
            run.seed,
            None if instance_dir is None else str(instance_dir),
            run.eval.sampler_buffer,
            run.eval.sampler_lookahead,
            run.model,
            run.eval.uniform_mix,
            run.learn.options,
            run.threads,
        )


# Per-process caches: a worker builds its domain once, loads each checkpoint once, and makes
# each instance once (a bin packing instance costs a solvability check).
_domains: dict[str, Any] = {}
_instances: dict[tuple[str, int], Any] = {}
_loaded: dict[tuple[str, str], Any] = {}


def _domain(domain_cfg: Mapping[str, Any]) -> tuple[str, Any]:
    key = json.dumps(domain_cfg, sort_keys=True)
    if key not in _domains:
        _domains[key] = make_planning_domain(domain_cfg)
    return key, _domains[key]


def _sampler(spec: str, domain: Any, setup: TrialSetup) -> Sampler:
    if spec == UNIFORM:
        return domain_uniform_sampler(domain)
    model, key = model_spec(setup.model, setup.model_options), (setup.model, spec)
    if key not in _loaded:
        _loaded[key] = model.load_sampler(spec, "cpu")
    return model.plan_with(domain, _loaded[key], setup)  # a fresh sampler (and buffer) per trial


def run_trial(setup: TrialSetup, sampler_spec: str, seed: int, repeat: int = 0) -> Trial:
    """Plan instance ``seed`` once, with its planner stream number ``repeat``."""
    key, domain = _domain(setup.domain_cfg)
    if (key, seed) not in _instances:
        _instances[(key, seed)] = InstanceStore(domain, setup.instance_dir).get(seed)
    rng = Streams(setup.run_seed).planner(seed, repeat)
    result = setup.planner.plan(domain, _instances[(key, seed)], _sampler(sampler_spec, domain, setup), rng)
    return Trial.from_search(seed, result, repeat)


def _run_trial_args(args: tuple) -> Trial:
    return run_trial(*args)


def run_pair(setup: TrialSetup, sampler_spec: str, seed: int, repeat: int, learned_first: bool) -> tuple[Trial, Trial]:
    """Plan instance ``seed`` with planner stream ``repeat`` by ``sampler_spec`` and by the uniform
    sampler, back to back in this process, ``learned_first`` deciding which goes first; returns
    (learned, uniform), each with its ``order``."""
    specs = (sampler_spec, UNIFORM) if learned_first else (UNIFORM, sampler_spec)
    first, second = (run_trial(setup, spec, seed, repeat) for spec in specs)
    first, second = dataclasses.replace(first, order=0), dataclasses.replace(second, order=1)
    return (first, second) if learned_first else (second, first)


def _run_pair_args(args: tuple) -> tuple[Trial, Trial]:
    return run_pair(*args)


class TrialRunner:
    """Runs trials serially or on ``workers`` spawned processes (kept for the runner's life)."""

    def __init__(self, setup: TrialSetup, workers: int = 1, progress_every_seconds: float = 5.0):
        self.setup, self.progress_every_seconds = setup, progress_every_seconds
        self.pool = (
            ProcessPoolExecutor(
                workers, mp_context=get_context("spawn"), initializer=_start_worker, initargs=(setup.threads,)
            )
            if workers > 1
            else None
        )

    def run(
        self,
        sampler_spec: str,
        seeds: Sequence[int],
        label: str = "",
        progress: Progress | None = None,
        repeats: int = 1,
    ) -> list[Trial]:
        """``repeats`` trials per seed, each with its own planner stream; progress shown under
        ``label`` (or counted on ``progress``)."""
        jobs = [(self.setup, sampler_spec, int(s), r) for s in seeds for r in range(repeats)]
        results = map(_run_trial_args, jobs) if self.pool is None else self.pool.map(_run_trial_args, jobs)
        own = progress is None and bool(label)
        if own:
            progress = Progress(label, len(jobs), "trials", log, self.progress_every_seconds)
        trials: list[Trial] = []
        solved = 0
        for trial in results:
            trials.append(trial)
            solved += trial.success
            if progress is not None:
                progress.update(1, f"{solved}/{len(trials)} solved" if own else "")
        if own and progress is not None:
            progress.close()
        return trials

    def run_pairs(
        self, sampler_spec: str, seeds: Sequence[int], label: str = "", repeats: int = 1
    ) -> tuple[list[Trial], list[Trial]]:
        """The searches of ``sampler_spec`` and of the uniform sampler, interleaved: each
        (instance, planner stream) by both back to back in one process, the learned one first in
        every other pair, so that the two sides of a pair run under the same load. Returns
        (learned trials, uniform trials), in the order of ``run``'s."""
        jobs = [
            (self.setup, sampler_spec, int(s), r, (i * repeats + r) % 2 == 0)
            for i, s in enumerate(seeds)
            for r in range(repeats)
        ]
        results = map(_run_pair_args, jobs) if self.pool is None else self.pool.map(_run_pair_args, jobs)
        progress = Progress(label or "pairs", len(jobs), "pairs", log, self.progress_every_seconds)
        learned: list[Trial] = []
        uniform: list[Trial] = []
        for a, b in results:
            learned.append(a)
            uniform.append(b)
            progress.update(1, f"{sum(t.success for t in learned)} vs {sum(t.success for t in uniform)} solved")
        progress.close()
        return learned, uniform

    def close(self) -> None:
        """Stop the workers; trials not yet begun (an interrupted run's) are dropped."""
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)


def _start_worker(threads: int) -> None:
    """A worker ignores SIGINT: Ctrl-C reaches the whole process group, and the parent alone
    reports it and stops the pool (its running trials finish, the queued ones are dropped). It
    runs torch on the run's ``threads``, as the parent does: with more, a network call's work
    would spread over threads whose CPU time a search does not count."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import torch  # loaded already with this module's registry: set here, in the worker, not at import

    torch.set_num_threads(threads)


def select_epoch(successes: Mapping[int, int]) -> int:
    """The epoch with the most successful selection trials; ties go to the earliest epoch."""
    if not successes:
        raise ValueError("no checkpoints to select from")
    best = max(successes.values())
    return min(e for e, s in successes.items() if s == best)


def selection_epochs(available: Sequence[int], every: int | None) -> list[int]:
    """Epochs tested by selection: every ``every``-th epoch that has a checkpoint, and the last.
    ``every`` None tests only the last epoch (no selection)."""
    available = sorted(available)
    if not available:
        return []
    if every is None:
        return [available[-1]]
    return sorted({e for e in available if e % every == 0} | {available[-1]})


def checkpoint_epochs(ckpt_dir: Path) -> dict[int, Path]:
    return {int(p.stem.split("_")[1]): p for p in ckpt_dir.glob("epoch_*.pt")}


def summarize(trials: Sequence[Trial], budget: Budget | None = None) -> dict[str, Any]:
    """Success rate with its Wilson interval, mean costs, coverage and, given the trials'
    ``budget``, the anytime curves ``success_by_budget`` (``gandi.plan.anytime``)."""
    n, successes = len(trials), sum(t.success for t in trials)
    low, high = wilson_interval(successes, n)
    out = {
        "success_rate": successes / n,
        "ci95_low": low,
        "ci95_high": high,
        "ci_method": "wilson",
        "repetitions": n,
        "instances": len({t.seed for t in trials}),
        "successes": successes,
        "mean_planning_seconds": float(np.mean([t.seconds for t in trials])),  # wall clock
        "mean_cpu_seconds": float(np.mean([t.cpu_seconds for t in trials])),
        "mean_expansions": float(np.mean([t.expansions for t in trials])),
        "mean_sampled_actions": float(np.mean([t.sampled_actions for t in trials])),
        "mean_checks": float(np.mean([t.checks for t in trials])),
        "mean_no_progress": float(np.mean([t.no_progress for t in trials])),
        **coverage(trials),
    }
    if budget is not None:
        out["success_by_budget"] = success_by_budget(trials, budget)
    return out


def coverage(trials: Sequence[Trial]) -> dict[str, Any]:
    """Where a sampler's actions landed, over all trials: the feasible share of its samples
    (overall and by the depth of the node they were drawn for) and, over the failed searches,
    the share of their budget spent on infeasible samples. A sampler collapsed onto infeasible
    actions shows a low feasible share and a failed-budget share near 1."""
    sampled: Counter[int] = Counter()
    feasible: Counter[int] = Counter()
    for t in trials:
        sampled.update(t.sampled_by_depth)
        feasible.update(t.feasible_by_depth)
    failed = [t for t in trials if not t.success]
    failed_sampled = sum(sum(t.sampled_by_depth.values()) for t in failed)
    failed_infeasible = failed_sampled - sum(sum(t.feasible_by_depth.values()) for t in failed)
    total = sum(sampled.values())
    return {
        "feasible_share": sum(feasible.values()) / total if total else None,
        "feasible_share_by_depth": {int(d): round(feasible[d] / sampled[d], 4) for d in sorted(sampled)},
        "failed_budget_infeasible": failed_infeasible / failed_sampled if failed_sampled else None,
    }
