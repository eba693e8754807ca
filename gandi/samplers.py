"""Action samplers: ``sample(context, k, rng)`` returns k actions for one context.

The planner (and the toy's evaluation) knows a sampler only through this call.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
import torch

from gandi.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.data import ActionScaler, ContextScaler
from gandi.errors import CheckpointError
from gandi.nets import ConditionalNet, NetSpec


class Sampler(Protocol):
    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        """k actions, shape (k, action_dim), for one context of shape context_shape."""


class UniformSampler:
    """Uniform over the domain's action box."""

    def __init__(self, scaler: ActionScaler):
        self.scaler = scaler

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.scaler.low, self.scaler.high, size=(k, self.scaler.dim))


def domain_uniform_sampler(domain: object) -> Sampler:
    """The domain's own uninformed sampler when it has one (stow: a uniform placement, then
    uniform base poses until one reaches it, as in the paper), else uniform over the action box."""
    make = getattr(domain, "uniform_sampler", None)
    if callable(make):
        return make()
    return UniformSampler(ActionScaler(np.asarray(domain.action_low), np.asarray(domain.action_high)))


class GeneratorSampler:
    """Samples from a trained generator G(z, c), mapped back from [-1, 1] to the action box.

    Noise comes from ``rng`` (numpy), so a sampler call is reproducible from the caller's
    generator and does not touch torch's global random state. Contexts are standardised with
    the training data's ``context_scaler`` before they reach the net.
    """

    def __init__(self, generator: ConditionalNet, scaler: ActionScaler, context_scaler: ContextScaler | None = None,
                 device: str = "cpu"):
        self.generator = generator.to(device).eval()
        self.scaler, self.device = scaler, torch.device(device)
        self.spec = generator.spec
        self.context_scaler = context_scaler

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> "GeneratorSampler":
        """Rebuild from an ``epoch_XXX.pt``: net, action box and context scaling are all in it."""
        ckpt = load_checkpoint(path, GENERATOR_FORMAT, map_location=device)
        try:
            net = ConditionalNet(NetSpec.from_dict(ckpt["generator_spec"]))
            net.load_state_dict(ckpt["generator"])
            meta = ckpt["meta"]
            scaler = ActionScaler(np.asarray(meta["action_low"]), np.asarray(meta["action_high"]))
            context_scaler = ContextScaler.from_lists(meta["context_mean"], meta["context_std"])
        except (KeyError, RuntimeError, TypeError) as e:
            raise CheckpointError(f"{path}: generator weights do not load: {e}") from e
        return cls(net, scaler, context_scaler, device)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        context = np.asarray(context, dtype=np.float32)
        if context.shape != self.spec.context_shape:
            raise ValueError(
                f"context has shape {context.shape}, expected {self.spec.context_shape} (domain.context_shape)"
            )
        return self.sample_batch(np.repeat(context[None], k, axis=0), rng)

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
    a problem) costs no network call. Refills draw ``buffer_size`` actions at once."""

    def __init__(self, inner: GeneratorSampler, buffer_size: int = 256):
        self.inner, self.buffer_size = inner, buffer_size
        self._buffers: dict[bytes, tuple[np.ndarray, int]] = {}

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        context = np.asarray(context, dtype=np.float32)
        key = context.tobytes()
        actions, used = self._buffers.get(key, (np.zeros((0, self.inner.scaler.dim)), 0))
        if used + k > len(actions):
            fresh = self.inner.sample(context, max(self.buffer_size, k), rng)
            actions, used = np.concatenate([actions[used:], fresh]), 0
        self._buffers[key] = (actions, used + k)
        return actions[used:used + k]
