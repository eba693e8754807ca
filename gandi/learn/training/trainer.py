"""A Lightning-style Trainer without the Lightning dependency.

A module (``TrainModule``) says *what* one step is (``training_step``) and which optimisers
it uses (``configure_optimizers``). The Trainer owns everything else: the epoch loop, the
budget (epochs and/or steps, whichever ends first), seeding and the random streams,
callbacks, logging, and the full training state so that a stopped run resumes exactly.

Data stay in memory as tensors; a ``BatchSource`` hands out one epoch of batches from the
Trainer's own seeded generator, so shuffling is part of the resumable state.
"""

from __future__ import annotations

import ast
import logging
import math
import random
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn

from gandi.core.errors import CheckpointError, ConfigError
from gandi.learn.nets import ConditionalNet
from gandi.learn.training.checkpoint import TRAINER_FORMAT, load_checkpoint

log = logging.getLogger(__name__)


class TrainModule(nn.Module):
    """What a model must provide to be trained by the Trainer."""

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        raise NotImplementedError

    def training_step(self, batch: Any, optimizers: dict[str, torch.optim.Optimizer]) -> dict[str, torch.Tensor]:
        """Run one update (the module steps its optimisers itself); return detached losses."""
        raise NotImplementedError

    def validation_step(self, batch: Any) -> dict[str, float]:
        """Metrics on held-out data; called once per epoch when the Trainer has ``val`` data."""
        return {}

    def random_generators(self) -> dict[str, torch.Generator]:
        """Random generators the module owns, whose state a resumed run must restore."""
        return {}

    def export_weights(self) -> dict[str, Any]:
        """The weights a per-epoch checkpoint keeps (what the evaluator needs)."""
        return {"state_dict": self.state_dict()}


class GeneratorModule(Protocol):
    """What a TrainModule that learns a generator (GAN, CVAE) offers beside training: draws,
    and the net that plans after training."""

    @property
    def sampling_generator(self) -> ConditionalNet: ...

    def sample(self, context: torch.Tensor, noise: torch.Generator | None = None) -> torch.Tensor: ...


class BatchSource(Protocol):
    def __len__(self) -> int:
        """Batches per epoch."""

    def epoch(self, generator: torch.Generator) -> Iterator[Any]:
        """One epoch of batches, shuffled with ``generator``."""


class ShuffledBatches:
    """Mini-batches over aligned tensors (rows are samples), reshuffled every epoch."""

    def __init__(self, tensors: Sequence[torch.Tensor], batch_size: int, drop_last: bool = False):
        n = len(tensors[0])
        if any(len(t) != n for t in tensors):
            raise ValueError("all tensors of a batch source need the same number of rows")
        if n == 0:
            raise ValueError("cannot train on an empty data set")
        if batch_size < 1:  # the settings' declared ranges keep a config's out of here
            raise ValueError(f"a batch size must be >= 1 (got {batch_size})")
        self.tensors, self.n, self.batch_size, self.drop_last = tuple(tensors), n, batch_size, drop_last

    def __len__(self) -> int:
        return self.n // self.batch_size if self.drop_last else math.ceil(self.n / self.batch_size)

    def epoch(self, generator: torch.Generator) -> Iterator[tuple[torch.Tensor, ...]]:
        perm = torch.randperm(self.n, generator=generator).to(self.tensors[0].device)
        for i in range(len(self)):
            idx = perm[i * self.batch_size : (i + 1) * self.batch_size]
            yield tuple(t[idx] for t in self.tensors)


class PairedBatches:
    """Batches that each hold a slice of two data sets (e.g. on- and off-target), both
    shuffled and cut into the same number of pieces, so each epoch sees all of both."""

    def __init__(self, first: Sequence[torch.Tensor], second: Sequence[torch.Tensor], batches: int):
        self.first, self.second = tuple(first), tuple(second)
        self.n1, self.n2 = len(first[0]), len(second[0])
        if self.n1 == 0 or self.n2 == 0:
            raise ValueError("both data sets of a paired batch source need at least one row")
        self.batches = max(1, min(batches, self.n1, self.n2))

    def __len__(self) -> int:
        return self.batches

    def epoch(self, generator: torch.Generator) -> Iterator[tuple[tuple[torch.Tensor, ...], tuple[torch.Tensor, ...]]]:
        if self.batches == 1:  # full batch: no shuffle, no copies
            yield self.first, self.second
            return
        p1 = torch.randperm(self.n1, generator=generator).tensor_split(self.batches)
        p2 = torch.randperm(self.n2, generator=generator).tensor_split(self.batches)
        for i1, i2 in zip(p1, p2):
            yield tuple(t[i1] for t in self.first), tuple(t[i2] for t in self.second)


class Callback:
    """Hooks the Trainer calls; ``state_dict`` is saved in ``last.pt`` and restored on resume."""

    def on_fit_start(self, trainer: Trainer, module: TrainModule) -> None: ...

    def on_epoch_end(self, trainer: Trainer, module: TrainModule, metrics: dict[str, float]) -> None: ...

    def on_fit_end(self, trainer: Trainer, module: TrainModule) -> None: ...

    def on_exception(self, trainer: Trainer, module: TrainModule, error: BaseException) -> None:
        """Training was stopped (an error, Ctrl-C) at an epoch boundary, in another callback."""

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


@dataclass
class FitResult:
    epochs: int  # total, including epochs before a resume
    steps: int  # total, including steps before a resume
    steps_run: int  # steps run by this call
    seconds: float  # time of this call
    resumed_from_epoch: int
    metrics: dict[str, float]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


class Trainer:
    """Runs ``module.training_step`` over epochs of batches until the budget is spent.

    ``max_epochs`` and ``max_steps`` (steps = ``training_step`` calls) may both be set; the
    first one reached ends training. ``fingerprint`` (plain, e.g. the resolved config) is
    stored in ``last.pt``; resuming with a different fingerprint is refused.
    """

    def __init__(
        self,
        *,
        max_epochs: int | None,
        max_steps: int | None = None,
        seed: int = 0,
        callbacks: Sequence[Callback] = (),
        logger: Any = None,
        device: str = "cpu",
        fingerprint: dict[str, Any] | None = None,
        log_prefix: str = "train/",
    ):
        if max_epochs is None and max_steps is None:  # the settings check their own (TrainSettings)
            raise ValueError("a Trainer needs max_epochs or max_steps to stop")
        self.max_epochs, self.max_steps = max_epochs, max_steps
        self.seed, self.device = seed, torch.device(device)
        self.callbacks, self.logger = list(callbacks), logger
        self.fingerprint = fingerprint or {}
        self.log_prefix = log_prefix
        self.epoch = 0  # epochs completed
        self.global_step = 0  # training_step calls completed
        self.should_stop = False
        self.generator = torch.Generator()
        self.optimizers: dict[str, torch.optim.Optimizer] = {}
        self.module: TrainModule | None = None
        # called before the state is taken: a batch of seeds (gandi.learn.training.seed_batch) copies its
        # optimiser state in
        self.before_state_dict: Callable[[], None] | None = None

    # ---- budget -------------------------------------------------------------------------
    def budget_spent(self) -> bool:
        return (self.max_epochs is not None and self.epoch >= self.max_epochs) or (
            self.max_steps is not None and self.global_step >= self.max_steps
        )

    # ---- state --------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        assert self.module is not None
        if self.before_state_dict is not None:
            self.before_state_dict()
        rng = {
            "torch": torch.get_rng_state(),
            "shuffle": self.generator.get_state(),
            "module": {k: g.get_state() for k, g in self.module.random_generators().items()},
        }
        if torch.cuda.is_available():
            rng["cuda"] = torch.cuda.get_rng_state_all()
        return {
            "epoch": self.epoch,
            "global_step": self.global_step,
            "module": self.module.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
            "callbacks": {f"{i}:{type(c).__name__}": c.state_dict() for i, c in enumerate(self.callbacks)},
            "rng": rng,
            "fingerprint": self.fingerprint,
        }

    def _restore(self, path: Path) -> None:
        state = load_checkpoint(path, TRAINER_FORMAT, map_location=str(self.device))
        if not same_fingerprint(state.get("fingerprint", {}), self.fingerprint):
            saved = state.get("fingerprint", {})
            keys = sorted(k for k in set(saved) | set(self.fingerprint) if saved.get(k) != self.fingerprint.get(k))
            raise ConfigError(
                f"{path}: written by a run with a different configuration (differs in: "
                f"{', '.join(keys)}); use a new output folder or the same settings to resume"
            )
        assert self.module is not None
        try:
            self.module.load_state_dict(state["module"])
            for k, opt in self.optimizers.items():
                opt.load_state_dict(state["optimizers"][k])
        except (KeyError, RuntimeError) as e:
            raise CheckpointError(f"{path}: does not fit this model: {e}") from e
        for i, c in enumerate(self.callbacks):
            c.load_state_dict(state["callbacks"].get(f"{i}:{type(c).__name__}", {}))
        torch.set_rng_state(state["rng"]["torch"])
        self.generator.set_state(state["rng"]["shuffle"])
        for k, g in self.module.random_generators().items():
            if k not in state["rng"].get("module", {}):
                raise CheckpointError(f"{path}: holds no state of the module's random generator {k!r}")
            g.set_state(state["rng"]["module"][k])
        if "cuda" in state["rng"] and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state["rng"]["cuda"])
        self.epoch, self.global_step = int(state["epoch"]), int(state["global_step"])

    # ---- the loop -----------------------------------------------------------------------
    def _run_epoch(self, module: TrainModule, train: BatchSource, val: Any) -> dict[str, float]:
        if not module.training:  # walking every submodule each (one-batch) epoch is not free
            module.train()
        sums: dict[str, torch.Tensor] = {}
        batches = 0
        for batch in train.epoch(self.generator):
            out = module.training_step(batch, self.optimizers)
            for k, v in out.items():
                sums[k] = sums[k] + v if k in sums else v
            batches += 1
            self.global_step += 1
            if self.max_steps is not None and self.global_step >= self.max_steps:
                break
        self.epoch += 1
        metrics = {f"{self.log_prefix}{k}": float(v) / batches for k, v in sums.items()}
        if val is not None:
            module.eval()
            with torch.no_grad():
                metrics.update({f"val/{k}": float(v) for k, v in module.validation_step(val).items()})
        if self.logger is not None:
            self.logger.log_metrics(metrics, step=self.epoch)
        return metrics

    def start(self, module: TrainModule, resume_from: str | Path | None = None) -> None:
        """Set up training ``module`` (seeds, shuffle generator, optimisers), restored from
        ``resume_from`` when it names an existing ``last.pt``."""
        seed_everything(self.seed)
        self.generator.manual_seed(self.seed)
        self.module = module.to(self.device)
        self.optimizers = module.configure_optimizers()
        self.should_stop = False
        if resume_from is not None and Path(resume_from).is_file():
            self._restore(Path(resume_from))
            log.info("resumed from %s at epoch %d (step %d)", resume_from, self.epoch, self.global_step)

    def fit(
        self,
        module: TrainModule,
        train: BatchSource,
        val: Any = None,
        resume_from: str | Path | None = None,
    ) -> FitResult:
        """Train ``module``; if ``resume_from`` names an existing ``last.pt``, continue from it."""
        self.start(module, resume_from)
        start_epoch, start_step, t0 = self.epoch, self.global_step, time.perf_counter()
        for cb in self.callbacks:
            cb.on_fit_start(self, module)
        metrics: dict[str, float] = {}
        while not self.budget_spent() and not self.should_stop:
            metrics = self._run_epoch(module, train, val)
            try:
                for cb in self.callbacks:
                    cb.on_epoch_end(self, module, metrics)
            except BaseException as error:
                # the state is at an epoch boundary here, so it can be saved and resumed exactly;
                # an interruption inside an epoch keeps the last save instead
                for cb in self.callbacks:
                    cb.on_exception(self, module, error)
                raise
        for cb in self.callbacks:
            cb.on_fit_end(self, module)
        module.eval()
        return FitResult(
            self.epoch, self.global_step, self.global_step - start_step, time.perf_counter() - t0, start_epoch, metrics
        )


def same_fingerprint(saved: dict[str, Any], current: dict[str, Any]) -> bool:
    """Whether a ``last.pt`` written under ``saved`` resumes under ``current``. A setting one
    lacks and the other holds as null is no difference: a key added since at its null default
    (``model.importance.node_cap``) leaves earlier runs resumable, as it leaves finished runs
    finished (``gandi.run.resume.changed_keys``)."""
    return _without_nulls(saved) == _without_nulls(current)


def _without_nulls(node: Any) -> Any:
    """``node`` with its null dict entries dropped, at any depth; fingerprint values are the
    ``repr`` of plain containers, read back with ``ast.literal_eval``."""
    if isinstance(node, str):
        try:
            node = ast.literal_eval(node)
        except (ValueError, SyntaxError):
            return node
    if isinstance(node, dict):
        return {k: _without_nulls(v) for k, v in node.items() if v is not None and v != "None"}
    if isinstance(node, (list, tuple)):
        return [_without_nulls(v) for v in node]
    return node
