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
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from gandi.config.identity import flat
from gandi.config.seed_ranges import FINAL_RANGE_START
from gandi.config.settings import RunSettings
from gandi.core.io import atomic_write_json, atomic_write_text
from gandi.core.progress import enter_stage, timed
from gandi.learn.fitting import fit_prepared, prepare_training
from gandi.learn.registry import model_spec
from gandi.learn.training.checkpoint import TRAINER_FORMAT, load_checkpoint
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training_job import TrainedSampler, TrainingJob, TrainingRequest
from gandi.plan.outcomes import TRIALS_FILE, rows_text
from gandi.run.checks import check_config
from gandi.run.experiment import Experiment, ExperimentFactory, experiment_factory
from gandi.run.provenance import launch_provenance, run_provenance
from gandi.run.resume import finished_already
from gandi.run.uniform_cache import Evaluate, SharedEvaluation, timed_evaluation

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
    model allows (``gandi.learn.training.seed_batch``); it returns ``{"seeds": {N: results}}``.

    A workdir that already holds a finished run of the same settings returns that run's results
    (a relaunched sweep skips its finished jobs); other settings raise ConfigError, unless
    ``overwrite=true``."""
    check_config(cfg)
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
    go through the stages together, under the provenance taken here, before any stage."""
    t0 = time.perf_counter()
    runs = [OpenedRun.open(cfg, workdir) for cfg, workdir in zip(configs, workdirs)]
    first = runs[0].settings
    launch = launch_provenance(first.rule_commit, on_final_range(first))
    written = []
    with contextlib.ExitStack() as stack:
        started = [stack.enter_context(r.started(launch)) for r in runs if r.results is None]
        if started:
            warn_unread_eval_keys(started[0])
        requests = [collect(r) for r in started]
        prepared = [targets(r, request) for r, request in zip(started, requests)]
        trained = train(started, prepared)
        for r, sampler in zip(started, trained):
            selection(r, sampler)
            evaluation(r, sampler)
            written.append(write(r, time.perf_counter() - t0))
    fresh = iter(written)
    return [r.results if r.results is not None else next(fresh) for r in runs]


def on_final_range(settings: RunSettings) -> bool:
    """Whether the run evaluates on the final range (``FINAL_RANGE_START``)."""
    return settings.planner is not None and max(settings.eval.eval_seeds(), default=0) >= FINAL_RANGE_START


def warn_unread_eval_keys(r: StartedRun) -> None:
    """Warn of the ``eval.*`` keys given on the command line that the run's domain does not
    read (the toy's metrics on a planning domain, selection on the toy)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return
    given = {o.partition("=")[0].lstrip("+~") for o in HydraConfig.get().overrides.task}
    unread = sorted(k for k in given if k.startswith("eval.") and k.removeprefix("eval.") not in r.experiment.eval_keys)
    if unread:
        log.warning("%s: not read by domain %s; ignored", ", ".join(unread), r.settings.domain_name)


def stages_of(settings: RunSettings, experiment: Experiment) -> frozenset[str]:
    """The stages a run goes through: those its ``stage`` setting asks for (``STAGES_TO``), less
    those its model (``gandi.learn.registry``) or its domain's experiment has nothing to do in.
    The one place this is decided."""
    trained = model_spec(settings.model).trained
    learns = trained or experiment.learns_untrained
    has = {
        "collect": learns or settings.stage == "collect",  # stage=collect fills the cache for any model
        "targets": learns,
        "train": learns,
        "selection": trained and experiment.selects,
        "evaluation": True,
    }
    return frozenset(stage for stage in STAGES_TO[settings.stage] if has[stage])


@dataclass
class OpenedRun:
    """One seed's run before it writes anything: its settings read, its domain built (so
    checked), and its results read back if its folder holds it finished already."""

    settings: RunSettings
    workdir: Path
    factory: ExperimentFactory
    results: dict[str, Any] | None  # its results.json, when finished already

    @classmethod
    def open(cls, cfg: DictConfig, workdir: Path) -> OpenedRun:
        """The run of ``cfg`` in ``workdir``: the one place the Hydra config is read."""
        settings = RunSettings.from_config(cfg)
        factory = experiment_factory(settings)
        results_path = workdir / "results.json"
        results = None
        if finished_already(settings.resolved, settings.overwrite, workdir, results_path.name):
            log.info("%s: finished already with these settings; skipped (overwrite=true reruns it)", results_path)
            results = json.loads(results_path.read_text())
        elif (workdir / "checkpoints" / "last.pt").is_file():  # a resume: its state must load before work starts
            load_checkpoint(workdir / "checkpoints" / "last.pt", TRAINER_FORMAT)
        return cls(settings, workdir, factory, results)

    @contextlib.contextmanager
    def started(self, launch: dict[str, Any]) -> Iterator[StartedRun]:
        """The run folder begun (its provenance from ``launch``, its resolved config, its
        TensorBoard logger, its experiment) until the job ends."""
        settings = self.settings
        torch.set_num_threads(settings.threads)
        recorded = run_provenance(self.workdir, launch, fresh=settings.overwrite)
        atomic_write_text(self.workdir / "config_resolved.yaml", OmegaConf.to_yaml(dict(settings.resolved)))
        logger = TensorBoardLogger(self.workdir / "tb", enabled_histograms=settings.learn.train.histograms)
        with contextlib.ExitStack() as stack:
            stack.callback(logger.close)
            experiment = self.factory(self.workdir, logger)
            stack.callback(experiment.close)
            evaluate = (
                timed_evaluation(experiment)
                if model_spec(settings.model).trained
                else SharedEvaluation(settings, experiment, recorded)
            )
            stages = stages_of(settings, experiment)
            yield StartedRun(settings, self.workdir, experiment, logger, stages, evaluate, recorded)


@dataclass
class StartedRun:
    """One seed's run as it goes through its stages."""

    settings: RunSettings
    workdir: Path
    experiment: Experiment
    logger: TensorBoardLogger
    stages: frozenset[str]  # the stages it goes through (``stages_of``)
    evaluate: Evaluate  # its evaluation: the experiment's, or shared by every train.* setting
    provenance: dict[str, Any]  # taken at launch (gandi.run.provenance.run_provenance)
    stage_seconds: dict[str, float] = field(default_factory=dict)

    def goes_through(self, stage: str) -> bool:
        return stage in self.stages


def collect(r: StartedRun) -> TrainingRequest | None:
    """1. The experience to learn from: the planning domains' uniform-sampler searches (cached,
    ``gandi.plan.experience``), the toy's samples of p and q."""
    enter_stage("collect")
    if not r.goes_through("collect"):
        return None
    with timed(r.stage_seconds, "collect"):
        return r.experiment.collect()


def targets(r: StartedRun, request: TrainingRequest | None) -> TrainingJob | TrainedSampler | None:
    """2. The model's training data (GANDI: its ratio fit and bootstrap resampling) and its module."""
    enter_stage("targets")
    if not r.goes_through("targets") or request is None:
        return None
    with timed(r.stage_seconds, "targets"):
        return prepare_training(request)


def train(runs: list[StartedRun], prepared: list[TrainingJob | TrainedSampler | None]) -> list[TrainedSampler | None]:
    """3. Each run's sampler, trained and checkpointed every epoch; the seeds as one batch where
    the model allows (their train seconds are the batch's). A sampler with nothing to train (the
    uniform sampler) is prepared already."""
    enter_stage("train")
    fitted = iter(fit_prepared([p for p in prepared if isinstance(p, TrainingJob)]))
    trained = [next(fitted) if isinstance(p, TrainingJob) else p for p in prepared]
    for r, sampler in zip(runs, trained):
        if sampler is not None:
            r.experiment.out["training"] = sampler.info
            if "train_seconds" in sampler.info:
                r.stage_seconds["train"] = sampler.info["train_seconds"]
    return trained


def selection(r: StartedRun, trained: TrainedSampler | None) -> None:
    """4. The weights to evaluate: the best epoch on the selection instances (the paper's protocol)."""
    enter_stage("selection")
    if r.goes_through("selection"):
        with timed(r.stage_seconds, "selection"):
            r.experiment.selection(trained)


def evaluation(r: StartedRun, trained: TrainedSampler | None) -> None:
    """5. The chosen sampler on the held-out instances (the toy: against fresh samples of p).
    An untrained sampler is evaluated once for every ``train.*`` setting (``gandi.run.uniform_cache``)."""
    enter_stage("evaluation")
    if r.goes_through("evaluation"):
        r.evaluate(trained, r.stage_seconds)


def write(r: StartedRun, seconds: float) -> dict[str, Any]:
    """6. results.json, and the run's settings and metrics as TensorBoard hparams."""
    enter_stage("write")
    results = {
        "domain": r.settings.domain_name,
        "model": r.settings.model,
        "seed": r.settings.seed,
        "provenance": r.provenance,  # shared results keep the provenance of where they were computed
        **r.experiment.out,
        "stage_seconds": r.stage_seconds,
        "seconds": round(seconds, 3),
    }
    scalars = {
        f"metrics/{k}": float(v) for k, v in results.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    settings = flat(r.settings.resolved)
    r.logger.log_hparams({k: settings.get(k) for k in HPARAM_KEYS}, scalars)
    results_path = r.workdir / "results.json"
    if r.experiment.outcomes:
        atomic_write_text(r.workdir / TRIALS_FILE, rows_text(r.experiment.outcomes))
    atomic_write_json(results_path, results)
    log.info("results: %s", json.dumps({k: v for k, v in results.items() if k != "training"}))
    log.info("wrote %s", results_path)
    return results
