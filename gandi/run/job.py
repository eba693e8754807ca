"""One job, stage by stage: ``run_seeds`` below reads top to bottom.

A job is one run, or with ``train.seeds`` one run per seed (``seed_config``). Every stage is
one function here; the domain's part of it is its experiment's (``gandi.run.experiment``).
The seeds go through each stage together, so that training, and training only, can take
them as one batch.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import torch
from omegaconf import DictConfig, OmegaConf

from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.io import atomic_write_json, atomic_write_text
from gandi.core.progress import enter_stage
from gandi.learn.checkpoint import TRAINER_FORMAT, load_checkpoint
from gandi.learn.fitting import TrainedSampler, TrainingJob, TrainingRequest, fit_prepared, prepare_training
from gandi.learn.logger import TensorBoardLogger
from gandi.learn.registry import model_spec
from gandi.plan.outcomes import TRIALS_FILE, rows_text
from gandi.run.experiment import Experiment, ExperimentFactory, experiment_factory
from gandi.run.provenance import provenance
from gandi.run.resume import finished_already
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

# the stages a run goes through, by its ``stage`` setting
STAGES_TO = {
    "collect": ("collect",),
    "train": ("collect", "targets", "train"),
    "all": ("collect", "targets", "train", "selection", "evaluation"),
}


def run(cfg: DictConfig, workdir: Path) -> dict[str, Any]:
    """Run one job into ``workdir`` and return its results (also written to results.json).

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
    """Each config's run (validated) in its workdir: finished runs are read back, the others
    go through the stages together."""
    t0 = time.perf_counter()
    runs = [SeedRun.open(cfg, workdir) for cfg, workdir in zip(configs, workdirs)]
    todo = [r for r in runs if r.results is None]
    with contextlib.ExitStack() as stack:
        for r in todo:
            stack.enter_context(r.started())
        if todo:
            warn_unread_eval_keys(todo[0])
        for r in todo:
            collect(r)
        for r in todo:
            targets(r)
        train(todo)
        for r in todo:
            selection(r)
            evaluation(r)
            write(r, time.perf_counter() - t0)
    return [cast(dict[str, Any], r.results) for r in runs]  # every run's written or read back


def warn_unread_eval_keys(r: SeedRun) -> None:
    """Warn of the ``eval.*`` keys given on the command line that the run's domain does not
    read (the toy's metrics on a planning domain, selection on the toy)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized() or r.experiment is None:
        return
    given = {o.partition("=")[0].lstrip("+~") for o in HydraConfig.get().overrides.task}
    unread = sorted(k for k in given if k.startswith("eval.") and k.removeprefix("eval.") not in r.experiment.eval_keys)
    if unread:
        log.warning("%s: not read by domain %s; ignored", ", ".join(unread), r.settings.domain["name"])


@dataclass
class SeedRun:
    """One seed's run as it goes through the stages."""

    cfg: DictConfig
    settings: RunSettings
    workdir: Path
    factory: ExperimentFactory
    results: dict[str, Any] | None = None  # its results.json, once written (or read back)
    experiment: Experiment | None = None
    logger: TensorBoardLogger | None = None
    request: TrainingRequest | None = None
    training: TrainingJob | TrainedSampler | None = None
    trained: TrainedSampler | None = None
    stage_seconds: dict[str, float] = field(default_factory=dict)

    @classmethod
    def open(cls, cfg: DictConfig, workdir: Path) -> SeedRun:
        """The run of ``cfg``: its settings read and its domain built (so checked) before anything is
        written, and its results read back if ``workdir`` holds them finished already."""
        settings = RunSettings.from_config(cfg)  # the one place the Hydra config is read
        run = cls(cfg, settings, workdir, experiment_factory(settings))
        results_path = workdir / "results.json"
        if finished_already(cfg, workdir, results_path.name):
            log.info("%s: finished already with these settings; skipped (overwrite=true reruns it)", results_path)
            run.results = json.loads(results_path.read_text())
        elif (workdir / "checkpoints" / "last.pt").is_file():  # a resume: its state must load before work starts
            load_checkpoint(workdir / "checkpoints" / "last.pt", TRAINER_FORMAT)
        return run

    @contextlib.contextmanager
    def started(self) -> Iterator[SeedRun]:
        """The run folder begun (its resolved config, its TensorBoard logger) until the job ends."""
        torch.set_num_threads(int(self.cfg.threads))
        atomic_write_text(self.workdir / "config_resolved.yaml", OmegaConf.to_yaml(self.cfg, resolve=True))
        self.logger = TensorBoardLogger(self.workdir / "tb", enabled_histograms=self.settings.learn.train.histograms)
        self.experiment = self.factory(self.workdir, self.logger)
        with contextlib.ExitStack() as stack:
            stack.callback(self.logger.close)
            stack.callback(self.experiment.close)
            yield self

    @property
    def out(self) -> dict[str, Any]:
        assert self.experiment is not None, "the run has started"
        return self.experiment.out

    def goes_through(self, stage: str) -> bool:
        return stage in STAGES_TO[self.settings.stage]

    @contextlib.contextmanager
    def timed(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        yield
        self.stage_seconds[stage] = round(time.perf_counter() - t0, 3)


def collect(r: SeedRun) -> None:
    """1. The experience to learn from: the planning domains' uniform-sampler searches (cached,
    ``gandi.plan.experience``), the toy's samples of p and q."""
    enter_stage("collect")
    assert r.experiment is not None
    if r.goes_through("collect") and r.experiment.collects:
        with r.timed("collect"):
            r.request = r.experiment.collect()


def targets(r: SeedRun) -> None:
    """2. The model's training data (GANDI: its ratio fit and bootstrap resampling) and its module."""
    enter_stage("targets")
    if r.goes_through("targets") and r.request is not None:
        with r.timed("targets"):
            r.training = prepare_training(r.request)


def train(runs: list[SeedRun]) -> None:
    """3. Each run's sampler, trained and checkpointed every epoch; the seeds as one batch where
    the model allows (their train seconds are the batch's)."""
    enter_stage("train")
    training = [r for r in runs if isinstance(r.training, TrainingJob)]
    trained = iter(fit_prepared([cast(TrainingJob, r.training) for r in training]))
    for r in runs:  # a TrainedSampler already: nothing to train (the uniform sampler)
        r.trained = next(trained) if isinstance(r.training, TrainingJob) else r.training
        if r.trained is not None:
            r.out["training"] = r.trained.info
            if "train_seconds" in r.trained.info:
                r.stage_seconds["train"] = r.trained.info["train_seconds"]


def selection(r: SeedRun) -> None:
    """4. The weights to evaluate: the best epoch on the selection instances (the paper's protocol)."""
    enter_stage("selection")
    assert r.experiment is not None
    if r.goes_through("selection") and r.experiment.selects:
        with r.timed("selection"):
            r.experiment.selection(r.trained)


def evaluation(r: SeedRun) -> None:
    """5. The chosen sampler on the held-out instances (the toy: against fresh samples of p).
    An untrained sampler is evaluated once for every ``train.*`` setting (``gandi.run.uniform_cache``)."""
    enter_stage("evaluation")
    experiment = r.experiment
    assert experiment is not None
    if not r.goes_through("evaluation"):
        return
    if model_spec(r.settings.model).trained:
        with r.timed("evaluation"):
            experiment.evaluation(r.trained)
        return
    with SharedResults(r.cfg).locked() as shared:
        stored = shared.load()
        if stored is None:
            with r.timed("evaluation"):
                experiment.evaluation(r.trained)
            shared.store(
                {**experiment.out, "stage_seconds": r.stage_seconds, "provenance": provenance()},
                experiment.outcomes,
            )
            return
        log.info(
            "model=%s: these settings were evaluated already, whatever train.*; results from %s",
            r.settings.model,
            shared.path,
        )
        stored, experiment.outcomes = shared.split(stored)
        experiment.out.update(stored, episodes=r.settings.episodes, shared_results=str(shared.path))
        r.stage_seconds.clear()  # nothing ran here


def write(r: SeedRun, seconds: float) -> None:
    """6. results.json, and the run's settings and metrics as TensorBoard hparams."""
    enter_stage("write")
    assert r.logger is not None
    results = {
        "domain": r.settings.domain["name"],
        "model": r.settings.model,
        "seed": r.settings.seed,
        "provenance": provenance(),  # shared results keep the provenance of where they were computed
        **r.out,
        "stage_seconds": r.stage_seconds,
        "seconds": round(seconds, 3),
    }
    scalars = {
        f"metrics/{k}": float(v) for k, v in results.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    r.logger.log_hparams({k: OmegaConf.select(r.cfg, k) for k in HPARAM_KEYS}, scalars)
    results_path = r.workdir / "results.json"
    if r.experiment is not None and r.experiment.outcomes:
        atomic_write_text(r.workdir / TRIALS_FILE, rows_text(r.experiment.outcomes))
    atomic_write_json(results_path, results)
    log.info("results: %s", json.dumps({k: v for k, v in results.items() if k != "training"}))
    log.info("wrote %s", results_path)
    r.results = results
