"""Entry point: ``python -m gandi.main [overrides]`` (Hydra). Thin: validate, set up the run
folder, dispatch to the domain's experiment, write results.json."""

from __future__ import annotations

import functools
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any, Callable

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from gandi.cli import finished_already, one_line_errors, resolve_printed_config
from gandi.config import validate
from gandi.domains import PLANNING_DOMAINS, check_context_shape, make_planning_domain
from gandi.errors import ConfigError
from gandi.io import atomic_write_json, atomic_write_text
from gandi.learn import check_networks
from gandi.logger import TensorBoardLogger
from gandi.schema import register_schema
from gandi.settings import RunSettings

log = logging.getLogger("gandi")

HPARAM_KEYS = ("domain.name", "model.name", "arch.kind", "optim.name", "seed", "train.max_epochs",
               "train.max_steps", "train.batch_size", "train.episodes")


Experiment = Callable[[RunSettings, Path, TensorBoardLogger], dict[str, Any]]


def _toy_experiment(run: RunSettings) -> Experiment:
    from gandi.run_toy import run_toy
    from tasks.toy_gmm import ToyConfigError, ToyGMM

    try:
        domain = ToyGMM.from_config(run.domain)
    except ToyConfigError as e:  # tasks do not depend on gandi; their messages name the key
        raise ConfigError(str(e)) from e
    check_context_shape(run.domain, domain.context_shape)
    return functools.partial(run_toy, domain=domain)


def _planning_experiment(run: RunSettings) -> Experiment:
    from gandi.run_planning import run_planning

    return functools.partial(run_planning, domain=make_planning_domain(run.domain))


# domain.name -> its experiment, built with the domain (and so its settings checked) up front;
# every planning domain of gandi.domains runs the planning experiment
EXPERIMENTS: dict[str, Callable[[RunSettings], Experiment]] = {"toy_gmm": _toy_experiment}


def _experiment(run: RunSettings) -> Experiment:
    name = run.domain["name"]
    make = EXPERIMENTS.get(name, _planning_experiment if name in PLANNING_DOMAINS else None)
    if make is None:
        raise ConfigError(f"domain.name: has no experiment; available: "
                          f"{', '.join([*EXPERIMENTS, *PLANNING_DOMAINS])} (got {name!r})")
    experiment = make(run)
    check_networks(run.learn, experiment.keywords["domain"])  # the domain the experiment was built with
    return experiment


def run(cfg: DictConfig, workdir: Path) -> dict[str, Any]:
    """Run one experiment into ``workdir`` and return its results (also written to results.json).

    A workdir that already holds a finished run of the same settings returns that run's results
    (a relaunched sweep skips its finished jobs); other settings raise ConfigError, unless
    ``overwrite=true``."""
    validate(cfg)
    settings = RunSettings.from_config(cfg)  # the one place the Hydra config is read
    experiment = _experiment(settings)
    results_path = workdir / "results.json"
    if finished_already(cfg, workdir, results_path.name):
        log.info("%s: finished already with these settings; skipped (overwrite=true reruns it)", results_path)
        return json.loads(results_path.read_text())
    torch.set_num_threads(int(cfg.threads))
    atomic_write_text(workdir / "config_resolved.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    logger = TensorBoardLogger(workdir / "tb", enabled_histograms=settings.learn.train.histograms)
    t0 = time.perf_counter()
    try:
        results = experiment(settings, workdir=workdir, logger=logger)
        results = {"domain": settings.domain["name"], "model": settings.model, "seed": settings.seed, **results,
                   "seconds": round(time.perf_counter() - t0, 3)}
        scalars = {f"metrics/{k}": float(v) for k, v in results.items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool)}
        logger.log_hparams({k: OmegaConf.select(cfg, k) for k in HPARAM_KEYS}, scalars)
    finally:
        logger.close()
    atomic_write_json(results_path, results)
    log.info("results: %s", json.dumps({k: v for k, v in results.items() if k != "training"}))
    log.info("wrote %s", results_path)
    return results


register_schema()  # before Hydra composes: the presets name the schema


@hydra.main(version_base="1.3", config_path="pkg://gandi_conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> float | None:
    results = run(cfg, Path(HydraConfig.get().runtime.output_dir))
    value = results.get("distance_to_p", results.get("success_rate"))
    return None if value is None else float(value)


if __name__ == "__main__":
    sys.argv[1:] = resolve_printed_config(sys.argv[1:])
    main()
