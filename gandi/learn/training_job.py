"""What a sampler's training takes, what a fit strategy makes of it, and what comes out.

``gandi.learn.fitting`` builds a model's targets from a ``TrainingRequest``; the model's fit
strategy (``ModelSpec.fit``, ``FitStrategy``) turns them into a ``TrainingJob`` (a module for the
trainer) or straight into a ``TrainedSampler`` (``sir``: its ratio is the model).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import torch

from gandi.learn.ratio.importance import RatioModule
from gandi.learn.settings import LearnSettings
from gandi.learn.training.callbacks import GeneratorSpread, MetricHistory
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training.trainer import ShuffledBatches, Trainer, TrainModule
from gandi.learn.training_data import TargetInputs
from gandi.plan.data import ActionScaler, ContextScaler, LabelledActions, LabelledDraws
from gandi.plan.samplers import Sampler


@dataclass
class TrainedSampler:
    sampler: Sampler
    info: dict[str, Any] = field(default_factory=dict)
    ratio: RatioModule | None = None  # the ratio net, where the model fit one (for measuring w_hat)


@dataclass(frozen=True)
class BaseTries:
    """Every base a staged sampler's searches tried (placement and base as actions, the episode's
    omega as context), labelled reached or not, and the box of those actions."""

    draws: LabelledDraws
    scaler: ActionScaler


@dataclass(frozen=True)
class TrainingRequest:
    """What training takes: an experiment's collected experience, for its sampler."""

    settings: LearnSettings
    data: LabelledActions
    scaler: ActionScaler
    workdir: Path
    logger: TensorBoardLogger | None
    draws: LabelledDraws | None = None  # every draw of the searches, where the experience kept them
    base_tries: BaseTries | None = None  # stow's bases tried, for a learned base proposal (domain.base_proposal)

    @property
    def checkpoint_dir(self) -> Path:
        return self.workdir / "checkpoints"


@dataclass
class Targets:
    """A model's training data, built: what its fit strategy starts from."""

    request: TrainingRequest
    inputs: TargetInputs  # the tensors the targets were built from, and the ratio where one was fit
    rows: tuple[torch.Tensor, ...]  # the builder's (actions, contexts[, weights])
    context_scaler: ContextScaler
    meta: dict[str, Any]  # what every checkpoint of the model carries (its name, its scalers)


@dataclass
class TrainingJob:
    """A generator's training, set up (module and trainer made) and not yet run."""

    request: TrainingRequest
    module: TrainModule
    trainer: Trainer
    batches: ShuffledBatches
    spread: GeneratorSpread
    context_scaler: ContextScaler
    info: dict[str, Any]
    ratio: RatioModule | None
    # (trained module, action box, context scaler, device) -> the sampler it plans as
    as_sampler: Callable[[TrainModule, ActionScaler, ContextScaler, str], Sampler]
    val: tuple[torch.Tensor, ...] | None = None  # held-out rows whose likelihood is logged every epoch
    held_out_nll: MetricHistory | None = None  # their negative log-likelihood, epoch by epoch

    @property
    def last_path(self) -> Path:
        return self.request.checkpoint_dir / "last.pt"


class FitStrategy(Protocol):
    """How a trained model becomes its sampler once its targets are built (``ModelSpec.fit``)."""

    # a model without epochs: the one file under checkpoints/ it plans with; None: it checkpoints
    # every epoch, and evaluation selects among them
    @property
    def checkpoint(self) -> str | None: ...

    def check_networks(self, settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> None:
        """Build the model's own networks once for the domain, raising ConfigError where they do not fit."""
        ...

    def prepare(self, targets: Targets) -> TrainingJob | TrainedSampler:
        """The job that trains the model, or the sampler itself where nothing is left to train."""
        ...
