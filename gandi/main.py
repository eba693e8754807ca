"""Entry point: ``python -m gandi.main [overrides]`` (Hydra). Thin: validate, set up the run
folder, dispatch to the domain's experiment, write results.json."""

from __future__ import annotations

import copy
import functools
import json
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from gandi.config.schema import register_schema
from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import ConfigError
from gandi.core.io import atomic_write_json, atomic_write_text
from gandi.learn.fitting import check_networks
from gandi.learn.logger import TensorBoardLogger
from gandi.learn.registry import model_spec
from gandi.plan.domains import PLANNING_DOMAINS, check_context_shape, make_planning_domain
from gandi.run.cli import finished_already, one_line_errors, resolve_printed_config
from gandi.run.experiment import Experiment, run_experiments
from gandi.run.uniform_cache import SharedResults

log = logging.getLogger("gandi")

HPARAM_KEYS = (
    "domain.name",
    "model.name",
    "arch.kind",
    "optim.name",
    "seed",
    "train.max_epochs",
    "train.max_steps",
    "train.batch_size",
    "train.episodes",
)


# (settings, workdir, logger) -> the experiment (a generator, gandi.run.experiment) of one run
ExperimentFactory = functools.partial[Experiment]


def _toy_experiment(run: RunSettings) -> ExperimentFactory:
    from gandi.run.toy import run_toy
    from gandi_tasks.toy_gmm import ToyConfigError, ToyGMM

    try:
        domain = ToyGMM.from_config(run.domain)
    except ToyConfigError as e:  # tasks do not depend on gandi; their messages name the key
        raise ConfigError(str(e)) from e
    check_context_shape(run.domain, domain.context_shape)
    return functools.partial(run_toy, domain=domain)


def _planning_experiment(run: RunSettings) -> ExperimentFactory:
    from gandi.run.planning import run_planning

    return functools.partial(run_planning, domain=make_planning_domain(run.domain))


# domain.name -> its experiment, built with the domain (and so its settings checked) up front;
# every planning domain of gandi.plan.domains runs the planning experiment
EXPERIMENTS: dict[str, Callable[[RunSettings], ExperimentFactory]] = {"toy_gmm": _toy_experiment}


def _experiment(run: RunSettings) -> ExperimentFactory:
    name = run.domain["name"]
    make = EXPERIMENTS.get(name, _planning_experiment if name in PLANNING_DOMAINS else None)
    if make is None:
        raise ConfigError(
            f"domain.name: has no experiment; available: {', '.join([*EXPERIMENTS, *PLANNING_DOMAINS])} (got {name!r})"
        )
    experiment = make(run)
    check_networks(run.learn, experiment.keywords["domain"])  # the domain the experiment was built with
    return experiment


def run(cfg: DictConfig, workdir: Path) -> dict[str, Any]:
    """Run one experiment into ``workdir`` and return its results (also written to results.json).

    With ``train.seeds`` the job runs each of those seeds, into ``workdir/seed<N>/`` (each
    folder exactly the run folder of ``seed=<N>`` alone), training them as one batch where the
    model allows (``gandi.learn.seed_batch``); it returns ``{"seeds": {N: results}}``.

    A workdir that already holds a finished run of the same settings returns that run's results
    (a relaunched sweep skips its finished jobs); other settings raise ConfigError, unless
    ``overwrite=true``."""
    validate(cfg)
    seeds = cfg.train.seeds
    if seeds is None:
        return run_seeds([cfg], [workdir])[0]
    configs = [seed_config(cfg, seed) for seed in seeds]
    results = run_seeds(configs, [workdir / f"seed{seed}" for seed in seeds])
    return {"seeds": dict(zip((int(s) for s in seeds), results))}


def seed_config(cfg: DictConfig, seed: int) -> DictConfig:
    """``cfg`` as the run of ``seed`` alone: ``seed=<N>`` and no ``train.seeds``."""
    single = copy.deepcopy(cfg)
    single.seed, single.train.seeds = int(seed), None
    return single


def run_seeds(configs: list[DictConfig], workdirs: list[Path]) -> list[dict[str, Any]]:
    """Run each config (validated) into its workdir (``run``'s work for each seed): finished
    runs are read back, the others run together (``gandi.run.experiment.run_experiments``)."""
    results: dict[int, dict[str, Any]] = {}
    pending: list[tuple[int, RunSettings, Path, TensorBoardLogger]] = []
    experiments: list[Experiment] = []
    t0 = time.perf_counter()
    try:
        for i, (cfg, workdir) in enumerate(zip(configs, workdirs)):
            settings = RunSettings.from_config(cfg)  # the one place the Hydra config is read
            factory = _experiment(settings)
            results_path = workdir / "results.json"
            if finished_already(cfg, workdir, results_path.name):
                log.info("%s: finished already with these settings; skipped (overwrite=true reruns it)", results_path)
                results[i] = json.loads(results_path.read_text())
                continue
            torch.set_num_threads(int(cfg.threads))
            atomic_write_text(workdir / "config_resolved.yaml", OmegaConf.to_yaml(cfg, resolve=True))
            logger = TensorBoardLogger(workdir / "tb", enabled_histograms=settings.learn.train.histograms)
            pending.append((i, settings, workdir, logger))
            if not model_spec(settings.model).trained and settings.stage == "all":
                results[i] = _run_untrained(
                    cfg, settings, factory(settings, workdir=workdir, logger=logger), workdir, logger, t0
                )
                continue
            experiments.append(factory(settings, workdir=workdir, logger=logger))
        to_train = [entry for entry in pending if entry[0] not in results]  # in the order of experiments
        for k, out in run_experiments(experiments):  # each seed's results.json as soon as it is done
            i, settings, workdir, logger = to_train[k]
            results[i] = _write_results(configs[i], settings, workdir, logger, out, time.perf_counter() - t0)
    finally:
        for _, _, _, logger in pending:
            logger.close()
    return [results[i] for i in range(len(configs))]


def _run_untrained(
    cfg: DictConfig, settings: RunSettings, experiment: Experiment, workdir: Path, logger: TensorBoardLogger, t0: float
) -> dict[str, Any]:
    """An untrained sampler's run: evaluated once for all ``train.*`` settings (``gandi.run.uniform_cache``)."""
    with SharedResults(cfg).locked() as shared:
        out = shared.load()
        if out is not None:
            log.info(
                "model=%s: these settings were evaluated already, whatever train.*; results from %s",
                settings.model,
                shared.path,
            )
            out = {
                **out,
                "episodes": settings.episodes,
                "shared_results": str(shared.path),
                "stage_seconds": {},
            }  # nothing ran here
        else:
            [(_, out)] = run_experiments([experiment])
            shared.store(out)
        return _write_results(cfg, settings, workdir, logger, out, time.perf_counter() - t0)


def _write_results(
    cfg: DictConfig,
    settings: RunSettings,
    workdir: Path,
    logger: TensorBoardLogger,
    out: dict[str, Any],
    seconds: float,
) -> dict[str, Any]:
    results = {
        "domain": settings.domain["name"],
        "model": settings.model,
        "seed": settings.seed,
        **out,
        "seconds": round(seconds, 3),
    }
    scalars = {
        f"metrics/{k}": float(v) for k, v in results.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    logger.log_hparams({k: OmegaConf.select(cfg, k) for k in HPARAM_KEYS}, scalars)
    results_path = workdir / "results.json"
    atomic_write_json(results_path, results)
    log.info("results: %s", json.dumps({k: v for k, v in results.items() if k != "training"}))
    log.info("wrote %s", results_path)
    return results


def objective(results: dict[str, Any]) -> float | None:
    """The value a sweeper gets from a job: its success rate (the toy: its distance to p), the
    mean over the seeds of a ``train.seeds`` job."""
    runs = list(results["seeds"].values()) if "seeds" in results else [results]
    values = [r.get("distance_to_p", r.get("success_rate")) for r in runs]
    if any(v is None for v in values):
        return None
    return float(sum(cast(list[float], values)) / len(values))


register_schema()  # before Hydra composes: the presets name the schema


@hydra.main(version_base="1.3", config_path="pkg://gandi_conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> float | None:
    return objective(run(cfg, Path(HydraConfig.get().runtime.output_dir)))


def cli() -> None:
    """The ``gandi`` console script, as ``python -m gandi.main``."""
    sys.argv[1:] = resolve_printed_config(sys.argv[1:])
    main()


if __name__ == "__main__":
    cli()
