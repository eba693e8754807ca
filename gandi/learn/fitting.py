"""From labelled search experience to a trained sampler: the model's training data and module
(``gandi.learn.registry``, ``gandi.learn.training_data``; the GAN for the paper's samplers), trained and
checkpointed every epoch.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from gandi.core.rng import Streams
from gandi.learn.callbacks import GeneratorSpread, ModelCheckpoint, ProgressLog, SampleFigures, WeightHistograms
from gandi.learn.checkpoint import save_checkpoint
from gandi.learn.gan import GANModule
from gandi.learn.generator import GeneratorSampler
from gandi.learn.importance import RatioModule
from gandi.learn.logger import TensorBoardLogger
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import SIRSettings
from gandi.learn.registry import model_spec
from gandi.learn.resampling import SIR_FORMAT, RatioScorer, ResamplingSampler
from gandi.learn.seed_batch import NotInStep, batchable, fit_seed_batch
from gandi.learn.settings import LearnSettings
from gandi.learn.sharpness import calibrated_temperature, candidate_weights, ess_share
from gandi.learn.trainer import FitResult, GeneratorModule, ShuffledBatches, Trainer, TrainModule, seed_everything
from gandi.learn.training_data import TargetInputs
from gandi.plan.data import ActionScaler, ContextScaler, LabelledActions, scalers_to_meta
from gandi.plan.samplers import Sampler, UniformSampler

log = logging.getLogger(__name__)


@dataclass
class TrainedSampler:
    sampler: Sampler
    info: dict[str, Any] = field(default_factory=dict)
    ratio: RatioModule | None = None  # gandi only, for measuring w_hat


def training_tensors(
    actions: np.ndarray, contexts: np.ndarray, scaler: ActionScaler, context_scaler: ContextScaler, device: str = "cpu"
) -> tuple[torch.Tensor, torch.Tensor]:
    """(actions in [-1, 1], standardised contexts) as the models train on them."""
    return (
        torch.as_tensor(scaler.to_unit(actions), dtype=torch.float32, device=device),
        torch.as_tensor(context_scaler.apply(contexts), dtype=torch.float32, device=device),
    )


def health_contexts(contexts: torch.Tensor, count: int = 8) -> torch.Tensor:
    """``count`` training contexts spread evenly over the rows (distinct where the data has them),
    at which ``GeneratorSpread`` measures the sampler's spread."""
    if contexts[0].numel() == 0:  # no context (the toy): one empty row
        return contexts[:1]
    unique = torch.unique(contexts, dim=0)
    pick = torch.linspace(0, len(unique) - 1, min(count, len(unique))).round().long()
    return unique[pick]


def check_networks(settings: LearnSettings, domain: Any) -> None:
    """Build the model's networks for ``domain`` once, before a run writes anything, so that an
    architecture that does not fit the domain (``arch=conv`` on a vector context) is refused up
    front, naming the key. The global torch rng is left as it was."""
    model = model_spec(settings.model)
    if model.targets is None:
        return
    action_dim, context_shape = len(domain.action_low), tuple(domain.context_shape)
    with torch.random.fork_rng(devices=[]):
        if model.checkpoint is None:  # a model with a generator
            model.build_module(settings, action_dim, context_shape)
        ConditionalNet(settings.arch.ratio(action_dim, context_shape))


@dataclass(frozen=True)
class TrainingRequest:
    """What ``train_sampler`` takes: an experiment's collected experience, for its sampler."""

    settings: LearnSettings
    data: LabelledActions
    scaler: ActionScaler
    workdir: Path
    logger: TensorBoardLogger | None


@dataclass
class TrainingJob:
    """A sampler's training, set up (targets built, module and trainer made) and not yet run."""

    request: TrainingRequest
    module: TrainModule
    trainer: Trainer
    batches: ShuffledBatches
    spread: GeneratorSpread
    context_scaler: ContextScaler
    info: dict[str, Any]
    ratio: RatioModule | None

    @property
    def last_path(self) -> Path:
        return self.request.workdir / "checkpoints" / "last.pt"


def prepare_training(request: TrainingRequest) -> TrainingJob | TrainedSampler:
    """The job that trains ``request``'s sampler, or the sampler itself when it is not trained
    (the uniform sampler). Builds the model's targets (GANDI fits its ratio net here) and its
    module, whose initial weights depend on the seed only."""
    settings, data, scaler, workdir, logger = (
        request.settings,
        request.data,
        request.scaler,
        request.workdir,
        request.logger,
    )
    name, tcfg = settings.model, settings.train
    model = model_spec(name)
    if model.targets is None:
        return TrainedSampler(UniformSampler(scaler), {"generator_steps": 0, "epochs": 0})
    device, seed = tcfg.device, tcfg.seed
    ckpt_dir = workdir / "checkpoints"
    t0 = time.perf_counter()
    context_scaler = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
    inputs = TargetInputs(
        settings,
        training_tensors(data.on_actions, data.on_contexts, scaler, context_scaler, device),
        training_tensors(data.off_actions, data.off_contexts, scaler, context_scaler, device),
        ckpt_dir,
        logger,
        info={"n_on_target": data.n_on, "n_off_target": data.n_off},
    )
    if data.on_omegas is not None and data.off_omegas is not None:
        omega_scaler = ContextScaler.fit(np.concatenate([data.on_omegas, data.off_omegas]))
        inputs.on_omega, inputs.off_omega = (
            torch.as_tensor(omega_scaler.apply(o), dtype=torch.float32, device=device)
            for o in (data.on_omegas, data.off_omegas)
        )
    targets = model.targets(inputs)
    info = inputs.info
    info["n_train"] = int(len(targets[0])) if targets else 0
    info["targets_seconds"] = round(time.perf_counter() - t0, 3)  # the training data: GANDI's ratio fit and bootstrap
    meta = {"model": name, **scalers_to_meta(scaler, context_scaler)}
    if model.checkpoint is not None:
        return ratio_sampler(request, inputs, context_scaler, meta)

    action_dim, context_shape = scaler.dim, data.context_shape
    seed_everything(seed)  # initial weights depend on the seed only
    module = model.build_module(settings, action_dim, tuple(context_shape))
    callbacks = [
        ModelCheckpoint(
            ckpt_dir, every_n_epochs=tcfg.checkpoint_every, meta=meta, last_every_seconds=tcfg.last_every_seconds
        ),
        ProgressLog(f"{name} seed {seed}", tcfg.progress_every_seconds),
    ]
    spread = GeneratorSpread(health_contexts(targets[1]), targets[0].std(dim=0), tcfg.figure_every, logger)
    callbacks.append(spread)
    if logger is not None:
        targets_np = scaler.from_unit(targets[0].cpu().numpy())
        shown = slice(0, min(1000, len(targets[0])))

        def draw(m: TrainModule):
            from gandi.core.plots import sample_scatter  # matplotlib: imported by runs that draw only

            # the figure's noise is its own, so drawing does not change training
            noise = torch.Generator().manual_seed(0)
            generated = scaler.from_unit(cast(GeneratorModule, m).sample(targets[1][shown], noise).cpu().numpy())
            return sample_scatter(targets_np[shown], generated, f"{name}: generated vs target", scaler.low, scaler.high)

        callbacks.append(SampleFigures(logger, "samples/generated_vs_target", tcfg.figure_every, draw))
        if tcfg.histograms:
            callbacks.append(WeightHistograms(logger, tcfg.histogram_every))
    trainer = Trainer(
        max_epochs=tcfg.max_epochs,
        max_steps=tcfg.max_steps,
        seed=seed,
        callbacks=callbacks,
        logger=logger,
        device=device,
        fingerprint=settings.resume_fingerprint(),
    )
    return TrainingJob(
        request, module, trainer, ShuffledBatches(targets, tcfg.batch_size), spread, context_scaler, info, inputs.ratio
    )


def ratio_sampler(
    request: TrainingRequest, inputs: TargetInputs, context_scaler: ContextScaler, meta: dict[str, Any]
) -> TrainedSampler:
    """A model without a generator (``sir``): its ratio net, saved with the action box and the
    context scaling it scores in as the model's one checkpoint, and the sampler it makes."""
    settings, scaler = request.settings, request.scaler
    assert inputs.ratio is not None, "the model's targets fit the ratio"
    sir = settings.options or SIRSettings()
    temperature = sharpen(inputs, sir, settings.train.seed)
    path = request.workdir / "checkpoints" / str(model_spec(settings.model).checkpoint)
    save_checkpoint(
        path,
        {
            "module": inputs.ratio.state_dict(),
            "spec": inputs.ratio.net.spec.to_dict(),
            "meta": meta,
            "temperature": temperature,
        },
        SIR_FORMAT,
    )
    inputs.info.update(epochs=0, generator_steps=0, train_seconds=0.0)
    scorer = RatioScorer(inputs.ratio, scaler, context_scaler, settings.train.device, temperature)
    sampler = ResamplingSampler(UniformSampler(scaler), scorer, scorer.settings_for(sir))
    return TrainedSampler(sampler, inputs.info, inputs.ratio)


def sharpen(inputs: TargetInputs, sir: SIRSettings, seed: int) -> float | None:
    """The ratio's mean effective share of a node's M·k uniform candidates (k = 3, the paper's)
    into the run's info, and with ``model.target_ess`` the temperature that brings it there."""
    assert inputs.ratio is not None, "the model's targets fit the ratio"
    on, off = inputs.ratio_inputs()
    contexts = torch.cat([on[1], off[1]])
    weights = candidate_weights(inputs.ratio, contexts, 3 * sir.candidates, Streams(seed).calibration())
    inputs.info["candidate_ess_share"] = round(ess_share(weights), 4)
    if sir.target_ess is None:
        return None
    temperature = calibrated_temperature(weights, sir.target_ess)
    inputs.info["fitted_temperature"] = temperature
    log.info(
        "sir: candidates' effective share %.3f at temperature 1; temperature %.3g for model.target_ess=%g",
        inputs.info["candidate_ess_share"],
        temperature,
        sir.target_ess,
    )
    return temperature


def finish_training(job: TrainingJob, result: FitResult) -> TrainedSampler:
    job.info.update(
        epochs=result.epochs,
        generator_steps=result.steps,
        train_seconds=round(result.seconds, 3),
        resumed_from_epoch=result.resumed_from_epoch,
        steps_per_second=round(result.steps_run / max(result.seconds, 1e-9), 1),
        spread_share=[round(v, 3) for v in job.spread.last or []],
    )
    sampler = GeneratorSampler(
        cast(GeneratorModule, job.module).sampling_generator,
        job.request.scaler,
        job.context_scaler,
        job.request.settings.train.device,
    )
    return TrainedSampler(sampler, job.info, job.ratio)


def train_sampler(
    settings: LearnSettings,
    data: LabelledActions,
    scaler: ActionScaler,
    workdir: Path,
    logger: TensorBoardLogger | None,
) -> TrainedSampler:
    """Train the sampler ``settings.model`` on ``data``; checkpoints go to ``workdir/checkpoints``."""
    prepared = prepare_training(TrainingRequest(settings, data, scaler, workdir, logger))
    return prepared if isinstance(prepared, TrainedSampler) else fit_prepared([prepared])[0]


def fit_prepared(jobs: Sequence[TrainingJob]) -> list[TrainedSampler]:
    """Each job's trained sampler. Plain GANs of one architecture and budget (the seeds of
    ``train.seeds``) train as one batch (``gandi.learn.seed_batch``); the others one after another."""
    results: list[FitResult] | None = None
    if batchable([j.module for j in jobs]):
        log.info("training seeds %s as one batch", ", ".join(str(j.trainer.seed) for j in jobs))
        try:
            results = fit_seed_batch(
                [j.trainer for j in jobs],
                [cast(GANModule, j.module) for j in jobs],  # batchable: plain GANs
                [j.batches for j in jobs],
                [j.last_path for j in jobs],
            )
            for j in jobs:  # their train_seconds are the batch's, once for all of them
                j.info["trained_with_seeds"] = [other.trainer.seed for other in jobs]
        except NotInStep as e:
            log.info("training the seeds one at a time: %s", e)
    if results is None:
        results = [j.trainer.fit(j.module, j.batches, resume_from=j.last_path) for j in jobs]
    return [finish_training(j, r) for j, r in zip(jobs, results)]
