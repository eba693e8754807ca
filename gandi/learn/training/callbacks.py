"""Trainer callbacks: checkpoints, early stopping, progress lines, TensorBoard figures and histograms,
the generator's spread."""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import torch

from gandi.core.progress import Progress
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, TRAINER_FORMAT, save_checkpoint
from gandi.learn.training.trainer import Callback, GeneratorModule, Trainer, TrainModule

log = logging.getLogger(__name__)


def epoch_checkpoint_name(epoch: int) -> str:
    return f"epoch_{epoch:03d}.pt"


class ModelCheckpoint(Callback):
    """Saves the evaluator's weights every ``every_n_epochs`` (None: only at the final epoch) and
    at the final epoch (``epoch_XXX.pt``, weights only), and the full training state in ``last.pt``.

    ``last.pt`` is written at the first and the final epoch, when a callback stops training
    with an exception, and otherwise at most every ``last_every_seconds``: a resume from any
    epoch boundary continues identically, and saving the full state of tiny nets after every
    one-batch epoch would double the cost of such epochs. A process killed mid-run loses at
    most that many seconds of training.
    """

    def __init__(
        self,
        dirpath: str | Path,
        every_n_epochs: int | None = 1,
        meta: dict[str, Any] | None = None,
        last_every_seconds: float = 10.0,
    ):
        self.dirpath = Path(dirpath)
        self.every_n_epochs = every_n_epochs
        self.meta = meta or {}
        self.last_every_seconds = last_every_seconds
        self._last_saved_at = -math.inf

    @property
    def last_path(self) -> Path:
        return self.dirpath / "last.pt"

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        final = trainer.budget_spent() or trainer.should_stop
        if (self.every_n_epochs is not None and trainer.epoch % self.every_n_epochs == 0) or final:
            payload = {"epoch": trainer.epoch, "global_step": trainer.global_step, "meta": self.meta}
            payload["metrics"] = metrics  # what the epoch logged: a held-out likelihood may choose it
            payload.update(module.export_weights())
            save_checkpoint(self.dirpath / epoch_checkpoint_name(trainer.epoch), payload, GENERATOR_FORMAT)
        if final or time.monotonic() - self._last_saved_at >= self.last_every_seconds:
            self.save_last(trainer)

    def save_last(self, trainer: Trainer) -> None:
        save_checkpoint(self.last_path, trainer.state_dict(), TRAINER_FORMAT)
        self._last_saved_at = time.monotonic()

    def on_exception(self, trainer: Trainer, module: TrainModule, error: BaseException) -> None:
        self.save_last(trainer)


class EarlyStopping(Callback):
    """Stops when ``monitor`` has not improved by ``min_delta`` for ``patience`` epochs, or at
    once when it is not finite (a diverged fit does not come back), and puts back the module's
    best weights at the end."""

    def __init__(self, monitor: str, patience: int, min_delta: float = 0.0, restore_best: bool = True):
        self.monitor, self.patience, self.min_delta, self.restore_best = monitor, patience, min_delta, restore_best
        self.best = math.inf
        self.best_epoch = 0
        self.best_state: dict[str, torch.Tensor] | None = None
        self.stopped_non_finite = False

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        value = metrics[self.monitor]
        if not math.isfinite(value):
            trainer.should_stop = True
            self.stopped_non_finite = True
        elif value < self.best - self.min_delta:
            self.best, self.best_epoch = value, trainer.epoch
            if self.restore_best:
                self.best_state = copy.deepcopy(module.state_dict())
        elif trainer.epoch - self.best_epoch >= self.patience:
            trainer.should_stop = True

    def on_fit_end(self, trainer: Trainer, module: TrainModule) -> None:
        if self.restore_best and self.best_state is not None:
            module.load_state_dict(self.best_state)

    def state_dict(self) -> dict[str, Any]:
        return {"best": self.best, "best_epoch": self.best_epoch, "best_state": self.best_state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.best = state.get("best", math.inf)
        self.best_epoch = state.get("best_epoch", 0)
        self.best_state = state.get("best_state")


class MetricHistory(Callback):
    """One logged metric's value at every epoch, kept across a resume (``values``)."""

    def __init__(self, key: str):
        self.key = key
        self.values: list[float] = []

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        self.values.append(float(metrics[self.key]))

    def state_dict(self) -> dict[str, Any]:
        return {"values": list(self.values)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.values = list(state.get("values", []))


class ProgressLog(Callback):
    """Training progress (``gandi.core.progress``): epochs done of the budget, rate, ETA and the
    latest metrics, as a bar on a terminal or a log line every ``every_seconds``."""

    def __init__(self, name: str, every_seconds: float = 5.0):
        self.name, self.every_seconds = name, every_seconds

    def on_fit_start(self, trainer: Trainer, module: TrainModule) -> None:
        total, done, unit = (
            (trainer.max_epochs, trainer.epoch, "epochs")
            if trainer.max_epochs
            else (trainer.max_steps, trainer.global_step, "steps")
        )
        self._unit = unit
        self._progress = Progress(self.name, total, unit, log, self.every_seconds, initial=done)

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        shown = " ".join(f"{k}={v:.4g}" for k, v in metrics.items())
        done = trainer.epoch if self._unit == "epochs" else trainer.global_step
        self._progress.update(done - self._progress.count, f"step {trainer.global_step} {shown}")

    def on_fit_end(self, trainer: Trainer, module: TrainModule) -> None:
        self._progress.close()


class SampleFigures(Callback):
    """Every ``every_n_epochs`` (and at the end) logs a scatter of generated vs target samples.

    Drawing samples uses torch's random stream; it runs on a forked copy, so logging figures
    never changes what is trained.
    """

    def __init__(self, logger: Any, tag: str, every_n_epochs: int, draw: Callable[[TrainModule], Any]):
        self.logger, self.tag, self.every_n_epochs, self.draw = logger, tag, every_n_epochs, draw

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        if trainer.epoch % self.every_n_epochs == 0 or trainer.budget_spent():
            with torch.random.fork_rng(devices=[]):
                figure = self.draw(module)
            self.logger.log_figure(self.tag, figure, step=trainer.epoch)


class WeightHistograms(Callback):
    """Every ``every_n_epochs`` logs a histogram of each parameter tensor of the module."""

    def __init__(self, logger: Any, every_n_epochs: int, prefix: str = "weights/"):
        self.logger, self.every_n_epochs, self.prefix = logger, every_n_epochs, prefix

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        if trainer.epoch % self.every_n_epochs == 0 or trainer.budget_spent():
            for name, p in module.named_parameters():
                self.logger.log_histogram(self.prefix + name, p.detach(), step=trainer.epoch)


class GeneratorSpread(Callback):
    """The sampler's spread for one context over the data's, per action dimension: about 1 for
    a sampler as broad as its targets, near 0 for one collapsed to a point (the training-health
    number the stow and reconfiguration conv presets were chosen on).

    For each of ``contexts`` (a few training contexts) it draws ``draws`` samples, takes their
    standard deviation per dimension, and divides the mean over contexts by the targets'
    standard deviation ``target_std``. Measured every ``every_n_epochs`` (logged as
    ``health/spread_min`` and ``health/spread_mean`` over dimensions) and at the end
    (``last``). Its noise is its own, so measuring does not change training.
    """

    def __init__(
        self, contexts: torch.Tensor, target_std: torch.Tensor, every_n_epochs: int, logger: Any = None, draws: int = 64
    ):
        self.contexts, self.target_std = contexts, target_std.clamp_min(1e-12)
        self.every_n_epochs, self.logger, self.draws = every_n_epochs, logger, draws
        self.last: list[float] | None = None
        self.last_epoch: int | None = None  # the epoch ``last`` was measured at

    def measure(self, module: TrainModule) -> list[float]:
        noise = torch.Generator().manual_seed(0)  # the modules draw noise on the CPU
        repeated = self.contexts.repeat_interleave(self.draws, dim=0)
        with torch.no_grad():
            samples = cast(GeneratorModule, module).sample(repeated, noise).reshape(len(self.contexts), self.draws, -1)
        return (samples.std(dim=1).mean(dim=0) / self.target_std).cpu().tolist()

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None:
        if trainer.epoch % self.every_n_epochs == 0 or trainer.budget_spent():
            self.last, self.last_epoch = self.measure(module), trainer.epoch
            if self.logger is not None:
                self.logger.log_metrics(
                    {"health/spread_min": min(self.last), "health/spread_mean": sum(self.last) / len(self.last)},
                    step=trainer.epoch,
                )

    def on_fit_end(self, trainer: Trainer, module: TrainModule) -> None:
        if self.last_epoch != trainer.epoch:  # e.g. a resumed run that had nothing left to train
            self.last, self.last_epoch = self.measure(module), trainer.epoch
