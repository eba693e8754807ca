"""Evaluating samplers by planning: trials, the paper's checkpoint selection, success rates.

A trial plans one instance (seed s) with a sampler and a planner rng seeded by (run seed, s),
and a fresh sampler buffer, so its outcome under a count budget depends on nothing else: the
trials can run in any order, in any number of worker processes, with identical results.
Workers are spawned processes, each with its own pybullet world, domain and samplers.
"""

from __future__ import annotations

import json
import logging
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from omegaconf import DictConfig, OmegaConf

from gandi.domains import make_planning_domain
from gandi.errors import ConfigError
from gandi.instances import InstanceStore
from gandi.models import model_spec
from gandi.rng import Streams
from gandi.samplers import Sampler, buffered_planning_sampler, domain_uniform_sampler
from gandi.search import PlannerSettings
from gandi.stats import wilson_interval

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


@dataclass(frozen=True)
class TrialSetup:
    """What all trials of a runner share, as plain values (it travels to worker processes)."""

    domain_cfg: Mapping[str, Any]
    planner: PlannerSettings
    run_seed: int
    instance_dir: str | None = None  # the instance cache (gandi.instances), or None
    sampler_buffer: int = 256  # generated actions per context and refill (BufferedSampler)
    sampler_lookahead: int = 0  # queued nodes whose buffers one network call fills (BufferedSampler)
    model: str = "gandi"  # the registry entry (gandi.models) that loads a checkpoint spec's sampler

    @classmethod
    def from_cfg(cls, cfg: DictConfig, planner: PlannerSettings, instance_dir: str | Path | None) -> "TrialSetup":
        return cls(OmegaConf.to_container(cfg.domain, resolve=True), planner, int(cfg.seed),
                   None if instance_dir is None else str(instance_dir), int(cfg.eval.sampler_buffer),
                   int(cfg.eval.sampler_lookahead), str(cfg.model.name))


# Per-process caches: a worker builds its domain once, loads each checkpoint once, and makes
# each instance once (a bin packing instance costs a solvability check).
_domains: dict[str, Any] = {}
_instances: dict[tuple[str, int], Any] = {}
_loaded: dict[tuple[str, str], Sampler] = {}


def _domain(domain_cfg: Mapping[str, Any]) -> tuple[str, Any]:
    key = json.dumps(domain_cfg, sort_keys=True)
    if key not in _domains:
        _domains[key] = make_planning_domain(domain_cfg)
    return key, _domains[key]


def _sampler(spec: str, domain: Any, setup: TrialSetup) -> Sampler:
    if spec == UNIFORM:
        return domain_uniform_sampler(domain)
    key = (setup.model, spec)
    if key not in _loaded:
        _loaded[key] = model_spec(setup.model).load_sampler(spec, "cpu")
    # a fresh buffer per trial keeps trials independent
    return buffered_planning_sampler(domain, _loaded[key], setup.sampler_buffer, setup.sampler_lookahead)


def run_trial(setup: TrialSetup, sampler_spec: str, seed: int) -> Trial:
    """Plan instance ``seed`` once."""
    key, domain = _domain(setup.domain_cfg)
    if (key, seed) not in _instances:
        _instances[(key, seed)] = InstanceStore(domain, setup.instance_dir).get(seed)
    result = setup.planner.plan(domain, _instances[(key, seed)], _sampler(sampler_spec, domain, setup),
                                Streams(setup.run_seed).planner(seed))
    s = result.stats
    return Trial(seed, result.success, s.seconds, s.expansions, s.sampled_actions, s.no_progress)


def _run_trial_args(args: tuple) -> Trial:
    return run_trial(*args)


class TrialRunner:
    """Runs trials serially or on ``workers`` spawned processes (kept for the runner's life)."""

    def __init__(self, setup: TrialSetup, workers: int = 1, progress_every_seconds: float = 5.0):
        if not isinstance(workers, int) or workers < 1:
            raise ConfigError(f"eval.workers must be an integer >= 1, got {workers!r}")
        self.setup, self.progress_every_seconds = setup, progress_every_seconds
        self.pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn")) if workers > 1 else None

    def run(self, sampler_spec: str, seeds: Sequence[int], label: str = "") -> list[Trial]:
        jobs = [(self.setup, sampler_spec, int(s)) for s in seeds]
        results = map(_run_trial_args, jobs) if self.pool is None else self.pool.map(_run_trial_args, jobs)
        trials: list[Trial] = []
        t0 = last = time.perf_counter()
        for trial in results:
            trials.append(trial)
            now = time.perf_counter()
            if label and (now - last >= self.progress_every_seconds or len(trials) == len(jobs)):
                last = now
                log.info("%s: %d/%d instances, %d solved, %.1f instances/s", label, len(trials), len(jobs),
                         sum(t.success for t in trials), len(trials) / max(now - t0, 1e-9))
        return trials

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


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


def summarize(trials: Sequence[Trial]) -> dict[str, Any]:
    n, successes = len(trials), sum(t.success for t in trials)
    low, high = wilson_interval(successes, n)
    return {"success_rate": successes / n, "ci95_low": low, "ci95_high": high, "ci_method": "wilson",
            "repetitions": n, "successes": successes,
            "mean_planning_seconds": float(np.mean([t.seconds for t in trials])),
            "mean_expansions": float(np.mean([t.expansions for t in trials])),
            "mean_sampled_actions": float(np.mean([t.sampled_actions for t in trials])),
            "mean_no_progress": float(np.mean([t.no_progress for t in trials]))}


def eval_seeds(cfg: DictConfig) -> list[int]:
    start = int(cfg.eval.seed_start)
    return list(range(start, start + int(cfg.eval.repetitions)))


def selection_seeds(cfg: DictConfig) -> list[int]:
    start = int(cfg.eval.select_seed_start)
    return list(range(start, start + int(cfg.eval.select_trials)))


def check_seed_ranges(cfg: DictConfig, training_end: int) -> None:
    """Training [collect.seed_start, training_end), selection and final evaluation seeds must not meet."""
    ranges = {"collect.seed_start": (int(cfg.collect.seed_start), training_end),
              "eval.select_seed_start": (int(cfg.eval.select_seed_start), int(cfg.eval.select_seed_start) + int(cfg.eval.select_trials)),
              "eval.seed_start": (int(cfg.eval.seed_start), int(cfg.eval.seed_start) + int(cfg.eval.repetitions))}
    names = list(ranges)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (a0, a1), (b0, b1) = ranges[a], ranges[b]
            if a0 < b1 and b0 < a1:
                raise ConfigError(f"instance seeds overlap: {a} range [{a0}, {a1}) meets {b} range [{b0}, {b1}); "
                                  "training, selection and evaluation instances must be disjoint")
