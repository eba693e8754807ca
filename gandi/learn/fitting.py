"""From labelled search experience to a trained sampler: the model's training data
(``gandi.learn.training_data``), then its fit strategy (``gandi.learn.registry``: train a module and
checkpoint it every epoch, or for ``sir`` save the ratio), and the training of the jobs that
result, the seeds of one batch together.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from gandi.learn.generators.gan import GANModule
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import family_of
from gandi.learn.registry import DEFAULT_FAMILY, model_spec
from gandi.learn.settings import LearnSettings
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training.module_fit import finish_training
from gandi.learn.training.seed_batch import NotInStep, batchable, fit_seed_batch
from gandi.learn.training.trainer import FitResult
from gandi.learn.training_data import TargetInputs
from gandi.learn.training_job import Targets, TrainedSampler, TrainingJob, TrainingRequest
from gandi.plan.data import ActionScaler, ContextScaler, LabelledActions, scalers_to_meta
from gandi.plan.samplers import UniformSampler

log = logging.getLogger(__name__)


def training_tensors(
    actions: np.ndarray, contexts: np.ndarray, scaler: ActionScaler, context_scaler: ContextScaler, device: str = "cpu"
) -> tuple[torch.Tensor, torch.Tensor]:
    """(actions in [-1, 1], standardised contexts) as the models train on them."""
    return (
        torch.as_tensor(scaler.to_unit(actions), dtype=torch.float32, device=device),
        torch.as_tensor(context_scaler.apply(contexts), dtype=torch.float32, device=device),
    )


def check_networks(settings: LearnSettings, domain: Any) -> None:
    """Build the model's networks for ``domain`` once, before a run writes anything, so that an
    architecture that does not fit the domain (``arch=conv`` on a vector context) is refused up
    front, naming the key. The global torch rng is left as it was."""
    model = model_spec(settings.model, settings.options)
    if model.targets is None:
        return
    action_dim, context_shape = len(domain.action_low), tuple(domain.context_shape)
    with torch.random.fork_rng(devices=[]):
        model.fit.check_networks(settings, action_dim, context_shape)
        ConditionalNet(settings.arch.ratio(action_dim, context_shape))


def prepare_training(request: TrainingRequest) -> TrainingJob | TrainedSampler:
    """The job that trains ``request``'s sampler, or the sampler itself when nothing is left to
    train (the uniform sampler; sir, once its ratio is fit). Builds the model's targets (GANDI and
    sir fit their ratio net here), then hands them to the model's fit strategy."""
    settings, data, scaler = request.settings, request.data, request.scaler
    model = model_spec(settings.model, settings.options)
    if model.targets is None:
        return TrainedSampler(UniformSampler(scaler), {"generator_steps": 0, "epochs": 0})
    device = settings.train.device
    t0 = time.perf_counter()
    context_scaler = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
    inputs = TargetInputs(
        settings,
        training_tensors(data.on_actions, data.on_contexts, scaler, context_scaler, device),
        training_tensors(data.off_actions, data.off_contexts, scaler, context_scaler, device),
        request.checkpoint_dir,
        request.logger,
        info={"n_on_target": data.n_on, "n_off_target": data.n_off},
    )
    if data.on_omegas is not None and data.off_omegas is not None:
        omega_scaler = ContextScaler.fit(np.concatenate([data.on_omegas, data.off_omegas]))
        inputs.on_omega, inputs.off_omega = (
            torch.as_tensor(omega_scaler.apply(o), dtype=torch.float32, device=device)
            for o in (data.on_omegas, data.off_omegas)
        )
    rows = model.targets(inputs)
    inputs.info["n_train"] = int(len(rows[0])) if rows else 0
    inputs.info["targets_seconds"] = round(time.perf_counter() - t0, 3)  # GANDI's ratio fit and bootstrap
    family = family_of(settings.options) or DEFAULT_FAMILY
    meta = {"model": settings.model, "family": family, **scalers_to_meta(scaler, context_scaler)}
    return model.fit.prepare(Targets(request, inputs, rows, context_scaler, meta))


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
    """Each job's trained sampler. Plain GANs of one architecture (the seeds of ``train.seeds``,
    each with its own rows) train as one batch (``gandi.learn.training.seed_batch``); the others one after another."""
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
        results = [j.trainer.fit(j.module, j.batches, val=j.val, resume_from=j.last_path) for j in jobs]
    return [finish_training(j, r) for j, r in zip(jobs, results)]
