"""``model.family=replay``: a model's target set itself as its generator, nothing trained.

A planning context draws its actions from the target rows whose contexts are nearest to it
(the ``model.replay_neighbours`` nearest, and every row tied with the last of them), each one
jittered by Gaussian noise of std ``model.replay_jitter`` in the normalised action space and
kept in the action box. For ``gan`` the set is the on-target actions, for ``gandi`` the
w_hat-bootstrapped pool (duplicates and all): the best that a generator of that set can do at
planning time, which isolates the generator from its targets (docs/generators.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.errors import CheckpointError
from gandi.learn.classifiers.feasibility import fit_draws
from gandi.learn.generators.generator import repeated_context
from gandi.learn.generators.weighted_draws import save_feasibility
from gandi.learn.options import FamilySettings
from gandi.learn.training.checkpoint import load_checkpoint, save_checkpoint
from gandi.learn.training_job import Targets, TrainedSampler
from gandi.plan.data import ActionScaler, ContextScaler, scalers_from_meta

REPLAY_FORMAT = "gandi.replay/1"
REPLAY_FILE = "replay.pt"


class ReplaySampler:
    """Draws jittered target actions at a context's nearest target rows (an ``ActionGenerator``)."""

    def __init__(
        self,
        actions: np.ndarray,
        contexts: np.ndarray,
        scaler: ActionScaler,
        context_scaler: ContextScaler | None,
        jitter: float,
        neighbours: int,
        source: Path | None = None,
    ):
        if len(actions) == 0 or len(actions) != len(contexts):
            raise ValueError(f"replay needs target rows with one context each (got {len(actions)}, {len(contexts)})")
        self.actions = np.asarray(actions, dtype=np.float64)  # in the normalised space [-1, 1]
        self.contexts = np.asarray(contexts, dtype=np.float64).reshape(len(contexts), -1)  # standardised
        self.context_shape = tuple(np.shape(contexts)[1:])
        self.scaler, self.context_scaler = scaler, context_scaler
        self.jitter, self.neighbours = float(jitter), int(neighbours)
        self.source, self.device = source, "cpu"
        self.feasibility: Any = None  # the classifier saved beside it, loaded once where a run weighs it

    def nearest_rows(self, context: np.ndarray) -> np.ndarray:
        """The indices of the target rows a standardised, flattened context draws from."""
        distances = np.square(self.contexts - context).sum(axis=1)
        if len(distances) <= self.neighbours:
            return np.arange(len(distances))
        last = np.partition(distances, self.neighbours - 1)[self.neighbours - 1]
        return np.flatnonzero(distances <= last)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.sample_batch(repeated_context(context, self.context_shape, k), rng)

    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per context row: contexts of shape (n, *context_shape)."""
        n = len(contexts)
        if self.context_scaler is not None:
            contexts = self.context_scaler.apply(contexts)
        flat = np.asarray(contexts, dtype=np.float64).reshape(n, -1)
        distinct, which = np.unique(flat, axis=0, return_inverse=True)
        picks = np.empty(n, dtype=np.int64)
        for i, context in enumerate(distinct):
            rows = np.flatnonzero(which.reshape(-1) == i)
            candidates = self.nearest_rows(context)
            picks[rows] = candidates[rng.integers(len(candidates), size=len(rows))]
        jittered = self.actions[picks] + self.jitter * rng.standard_normal((n, self.actions.shape[1]))
        return self.scaler.from_unit(np.clip(jittered, -1.0, 1.0))

    def save(self, path: Path, meta: dict[str, Any]) -> Path:
        payload = {
            "actions": self.actions.tolist(),
            "contexts": self.contexts.reshape((len(self.contexts), *self.context_shape)).tolist(),
            "context_shape": list(self.context_shape),
            "jitter": self.jitter,
            "neighbours": self.neighbours,
            "meta": meta,
        }
        return save_checkpoint(path, payload, REPLAY_FORMAT)

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> ReplaySampler:
        """Rebuild from a ``replay.pt``: the target rows, the action box and the context scaling."""
        ckpt = load_checkpoint(path, REPLAY_FORMAT, map_location=device)
        try:
            scaler, context_scaler = scalers_from_meta(ckpt["meta"])
            shape = tuple(int(s) for s in ckpt["context_shape"])
            contexts = np.asarray(ckpt["contexts"], dtype=np.float64).reshape((-1, *shape))
            return cls(
                np.asarray(ckpt["actions"]),
                contexts,
                scaler,
                context_scaler,
                ckpt["jitter"],
                ckpt["neighbours"],
                Path(path),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise CheckpointError(f"{path}: replay targets do not load: {e}") from e


class ReplayFit:
    """The fit strategy of ``model.family=replay``: the targets saved as the sampler, no epochs."""

    checkpoint = REPLAY_FILE

    def check_networks(self, settings: Any, action_dim: int, context_shape: tuple[int, ...]) -> None:
        """Replay has no networks to fit the domain."""

    def prepare(self, targets: Targets) -> TrainedSampler:
        request, (actions, contexts) = targets.request, targets.rows[:2]
        options = request.settings.options
        assert isinstance(options, FamilySettings)
        if options.feasibility:
            save_feasibility(request.checkpoint_dir, fit_draws(targets))
        sampler = ReplaySampler(
            actions.cpu().numpy(),
            contexts.cpu().numpy(),
            request.scaler,
            targets.context_scaler,
            options.replay_jitter,
            options.replay_neighbours,
        )
        sampler.source = sampler.save(request.checkpoint_dir / REPLAY_FILE, targets.meta)
        info = targets.inputs.info
        info.update(epochs=0, generator_steps=0, train_seconds=0.0, replay_rows=len(actions))
        return TrainedSampler(sampler, info, targets.inputs.ratio)
