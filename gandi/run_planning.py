"""The planning experiment: collect search experience with the uniform sampler, train the
configured sampler on the first ``train.episodes`` episodes, and measure the planner's
success rate with it on held-out instances."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from gandi.data import ActionScaler
from gandi.errors import ConfigError
from gandi.experience import Episode, ExperienceCache, collect, labelled_actions
from gandi.learn import train_sampler
from gandi.logger import TensorBoardLogger
from gandi.samplers import BufferedSampler, GeneratorSampler, Sampler, UniformSampler
from gandi.search import Budget, SearchResult, search
from gandi.stats import wilson_interval
from tasks.base import PlanningDomain

log = logging.getLogger(__name__)


def planner_budget(cfg: DictConfig) -> Budget:
    b = cfg.planner.budget
    return Budget(seconds=b.seconds, max_samples=b.max_samples, max_expansions=b.max_expansions)


def plan(cfg: DictConfig, domain: PlanningDomain, instance: Any, sampler: Sampler, rng: np.random.Generator) -> SearchResult:
    p = cfg.planner
    return search(domain, instance, sampler, rng, k=int(p.k), policy=p.policy, budget=planner_budget(cfg),
                  reconsider=bool(p.reconsider), reconsider_penalty=float(p.reconsider_penalty))


def experience_cache(cfg: DictConfig, domain: PlanningDomain) -> ExperienceCache:
    fields = {"domain": OmegaConf.to_container(cfg.domain, resolve=True),
              "planner": OmegaConf.to_container(cfg.planner, resolve=True),
              "seed_start": int(cfg.collect.seed_start), "sampler": "uniform"}
    if fields["planner"]["budget"].get("seconds") is not None:
        log.warning("collecting under a wall-clock budget: the data depend on this machine's speed")
    return ExperienceCache(Path(cfg.collect.cache_dir) / domain.name, fields)


def collect_experience(cfg: DictConfig, domain: PlanningDomain, n_episodes: int) -> tuple[list[Episode], ExperienceCache]:
    """The first ``n_episodes`` successful uniform-sampler episodes (collected or from the cache)."""
    cache = experience_cache(cfg, domain)
    uniform = UniformSampler(ActionScaler(domain.action_low, domain.action_high))

    def run_episode(seed: int) -> Episode | None:
        instance = domain.instance(seed)
        result = plan(cfg, domain, instance, uniform, np.random.default_rng([seed, 7]))
        if not result.success:
            return None
        return Episode.from_search(seed, domain.omega(instance), domain.initial_state(instance), result)

    log.info("experience cache %s: %d episodes there, %d wanted", cache.dir, cache.n_success, n_episodes)
    episodes = collect(cache, n_episodes, run_episode, max_searches=cfg.collect.max_searches,
                       progress_every_seconds=float(cfg.collect.progress_every_seconds))
    if int(cache.manifest["next_seed"]) > int(cfg.eval.seed_start):
        raise ConfigError(f"training seeds reached {cache.manifest['next_seed']}, past eval.seed_start="
                          f"{cfg.eval.seed_start}: evaluation instances would overlap training data")
    return episodes, cache


def evaluate(cfg: DictConfig, domain: PlanningDomain, sampler: Sampler) -> dict[str, Any]:
    """Success rate of the planner with ``sampler`` on ``eval.repetitions`` held-out instances."""
    n, start = int(cfg.eval.repetitions), int(cfg.eval.seed_start)
    results = []
    t0 = last = time.perf_counter()
    for r in range(n):
        seed = start + r
        results.append(plan(cfg, domain, domain.instance(seed), sampler, np.random.default_rng([int(cfg.seed), seed])))
        now = time.perf_counter()
        if now - last >= float(cfg.collect.progress_every_seconds) or r == n - 1:
            last = now
            log.info("evaluate: %d/%d instances, %d solved, %.1f instances/s", r + 1, n,
                     sum(x.success for x in results), (r + 1) / (now - t0))
    successes = sum(x.success for x in results)
    low, high = wilson_interval(successes, n)
    return {
        "success_rate": successes / n, "ci95_low": low, "ci95_high": high, "ci_method": "wilson",
        "repetitions": n, "budget": OmegaConf.to_container(cfg.planner.budget, resolve=True),
        "mean_planning_seconds": float(np.mean([x.stats.seconds for x in results])),
        "mean_expansions": float(np.mean([x.stats.expansions for x in results])),
        "mean_sampled_actions": float(np.mean([x.stats.sampled_actions for x in results])),
    }


def run_planning(cfg: DictConfig, domain: PlanningDomain, workdir: Path, logger: TensorBoardLogger | None) -> dict[str, Any]:
    scaler = ActionScaler(domain.action_low, domain.action_high)
    episodes_wanted = cfg.train.episodes
    out: dict[str, Any] = {"episodes": episodes_wanted}
    if cfg.stage == "collect" or cfg.model.name != "uniform":
        if episodes_wanted is None:
            raise ConfigError(f"train.episodes must be set for model={cfg.model.name} on {domain.name}")
        episodes, cache = collect_experience(cfg, domain, int(episodes_wanted))
        out["experience"] = {"cache": str(cache.dir), "episodes": len(episodes),
                             "failed_searches": len(cache.manifest["failed_seeds"])}
        if cfg.stage == "collect":
            return out
        data = labelled_actions(episodes)
        trained = train_sampler(cfg, data, scaler, workdir, logger)
        assert isinstance(trained.sampler, GeneratorSampler)
        sampler: Sampler = BufferedSampler(trained.sampler)
        out["training"] = trained.info
    else:
        sampler = UniformSampler(scaler)
    out.update(evaluate(cfg, domain, sampler))
    if logger is not None:
        logger.log_metrics({"eval/success_rate": out["success_rate"]}, step=0)
    return out
