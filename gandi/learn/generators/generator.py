"""A trained generator as a sampler (``GeneratorSampler``), buffered per context
(``BufferedSampler``), and as evaluation plans with it (``buffered_planning_sampler``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from gandi.core.errors import CheckpointError
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import NetSpec
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.plan.data import ActionScaler, ContextScaler, scalers_from_meta
from gandi.plan.samplers import UniformMix, context_key, domain_uniform_sampler, planning_sampler
from gandi.plan.search import Sampler
from gandi_tasks.base import PlanningDomain


class ActionGenerator(Protocol):
    """What ``BufferedSampler`` draws from: a generator of actions in the action box, one per
    context row (``GeneratorSampler``, or one weighed by the feasibility model)."""

    scaler: ActionScaler

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray: ...

    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


def repeated_context(context: np.ndarray, shape: tuple[int, ...], k: int) -> np.ndarray:
    """``context`` as k rows of float32, or a ValueError where it is not of ``shape``."""
    context = np.asarray(context, dtype=np.float32)
    if context.shape != tuple(shape):
        raise ValueError(f"context has shape {context.shape}, expected {tuple(shape)} (domain.context_shape)")
    return np.repeat(context[None], k, axis=0)


class GeneratorSampler:
    """Samples from a trained generator G(z, c), mapped back from [-1, 1] to the action box.

    Noise comes from ``rng`` (numpy), so a sampler call is reproducible from the caller's
    generator and does not touch torch's global random state. Contexts are standardised with
    the training data's ``context_scaler`` before they reach the net.
    """

    def __init__(
        self,
        generator: ConditionalNet,
        scaler: ActionScaler,
        context_scaler: ContextScaler | None = None,
        device: str = "cpu",
        source: Path | None = None,
    ):
        self.generator = generator.to(device).eval()
        self.scaler, self.device = scaler, torch.device(device)
        self.spec = generator.spec
        self.context_scaler = context_scaler
        self.source = source  # the checkpoint it was loaded from, where it was
        self.feasibility: Any = None  # the classifier saved beside it, loaded once where a run weighs it

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> GeneratorSampler:
        """Rebuild from an ``epoch_XXX.pt``: net, action box and context scaling are all in it."""
        ckpt = load_checkpoint(path, GENERATOR_FORMAT, map_location=device)
        try:
            net = ConditionalNet(NetSpec.from_dict(ckpt["generator_spec"]))
            net.load_state_dict(ckpt["generator"])
            scaler, context_scaler = scalers_from_meta(ckpt["meta"])
        except (KeyError, RuntimeError, TypeError) as e:
            raise CheckpointError(f"{path}: generator weights do not load: {e}") from e
        return cls(net, scaler, context_scaler, device, Path(path))

    @property
    def context_shape(self) -> tuple[int, ...]:
        return tuple(self.spec.context_shape)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.sample_batch(repeated_context(context, self.context_shape, k), rng)

    @torch.no_grad()
    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per context row: contexts of shape (n, *context_shape)."""
        n = len(contexts)
        if self.context_scaler is not None:
            contexts = self.context_scaler.apply(contexts)
        z = torch.as_tensor(rng.standard_normal((n, self.spec.in_dim), dtype=np.float32), device=self.device)
        c = torch.as_tensor(np.ascontiguousarray(contexts, dtype=np.float32), device=self.device)
        return self.scaler.from_unit(self.generator(z, c).cpu().numpy())


class BufferedSampler:
    """Wraps a GeneratorSampler with a buffer of generated actions per context, so a planner
    node whose context was seen before (bin packing and stow condition on omega, fixed within
    a problem) costs no network call. Refills draw ``buffer_size`` actions at once.

    Where contexts change per node (reconfiguration), ``lookahead`` > 0 lets the planner batch:
    when a node's buffer runs dry it passes the contexts of the next ``lookahead`` queued nodes
    to ``prefetch``, which fills all their buffers in one network call."""

    def __init__(self, inner: ActionGenerator, buffer_size: int = 256, lookahead: int = 0):
        self.inner, self.buffer_size, self.lookahead = inner, buffer_size, lookahead
        self._buffers: dict[bytes, tuple[np.ndarray, int]] = {}

    def _remaining(self, key: bytes) -> int:
        actions, used = self._buffers.get(key, (None, 0))
        return 0 if actions is None else len(actions) - used

    def needs_refill(self, context: np.ndarray, k: int) -> bool:
        return self._remaining(context_key(context)) < k

    def prefetch(self, contexts: list[np.ndarray], k: int, rng: np.random.Generator) -> None:
        """Refill, in one network call, every distinct context with fewer than k actions left."""
        dry: dict[bytes, np.ndarray] = {}
        for c in contexts:
            c = np.asarray(c, dtype=np.float32)
            key = c.tobytes()
            if key not in dry and self._remaining(key) < k:
                dry[key] = c
        if not dry:
            return
        size = max(self.buffer_size, k)
        fresh = self.inner.sample_batch(np.repeat(np.stack(list(dry.values())), size, axis=0), rng)
        for i, key in enumerate(dry):
            self._append(key, fresh[i * size : (i + 1) * size])

    def _append(self, key: bytes, fresh: np.ndarray) -> None:
        actions, used = self._buffers.get(key, (np.zeros((0, self.inner.scaler.dim)), 0))
        self._buffers[key] = (np.concatenate([actions[used:], fresh]), 0)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        context = np.asarray(context, dtype=np.float32)
        key = context.tobytes()
        if self._remaining(key) < k:
            self._append(key, self.inner.sample(context, max(self.buffer_size, k), rng))
        actions, used = self._buffers[key]
        self._buffers[key] = (actions, used + k)
        return actions[used : used + k]


def buffered_planning_sampler(
    domain: PlanningDomain, generator: ActionGenerator, buffer_size: int, lookahead: int, uniform_mix: float = 0.0
) -> Sampler:
    """A trained generator as evaluation plans with it: buffered per context (a fresh buffer
    for each search keeps searches independent), the domain's discrete choice in front, and
    with ``uniform_mix`` > 0 each action drawn from the domain's uninformed sampler with that
    probability (``UniformMix``)."""
    learned = planning_sampler(domain, BufferedSampler(generator, buffer_size, lookahead))
    if uniform_mix == 0.0:
        return learned
    return UniformMix(learned, domain_uniform_sampler(domain), uniform_mix)
