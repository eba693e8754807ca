"""Plain containers for what the learner learns from, and the action normalisation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gandi.core.errors import ConfigError


@dataclass(frozen=True)
class ActionScaler:
    """Affine map between the domain's action box [low, high] and [-1, 1]^d (what the nets see)."""

    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        low, high = np.asarray(self.low, float), np.asarray(self.high, float)
        if low.shape != high.shape or low.ndim != 1 or not np.all(high > low):
            raise ConfigError(f"domain.action_low/action_high must be 1-D with high > low, got {low} and {high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @property
    def dim(self) -> int:
        return len(self.low)

    def to_unit(self, a: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(a, float) - self.low) / (self.high - self.low) - 1.0

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        return self.low + (np.asarray(u, float) + 1.0) * 0.5 * (self.high - self.low)


@dataclass(frozen=True)
class ContextScaler:
    """Standardises contexts feature-wise (e.g. omega = [n_obj, size] spans 5-8 and 0.05-0.11)
    with the training data's mean and std; constant features are only centred."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, contexts: np.ndarray) -> ContextScaler:
        c = np.asarray(contexts, float)
        mean = c.mean(axis=0) if len(c) else np.zeros(c.shape[1:])
        std = c.std(axis=0) if len(c) else np.ones(c.shape[1:])
        return cls(mean, np.where(std > 1e-8, std, 1.0))

    @classmethod
    def from_lists(cls, mean: list, std: list) -> ContextScaler:
        return cls(np.asarray(mean, float), np.asarray(std, float))

    def apply(self, contexts: np.ndarray) -> np.ndarray:
        return (np.asarray(contexts, float) - self.mean) / self.std


def scalers_to_meta(scaler: ActionScaler, context_scaler: ContextScaler) -> dict[str, list]:
    """The action box and context scaling as a checkpoint's plain ``meta`` entries."""
    return {
        "action_low": scaler.low.tolist(),
        "action_high": scaler.high.tolist(),
        "context_mean": context_scaler.mean.tolist(),
        "context_std": context_scaler.std.tolist(),
    }


def scalers_from_meta(meta: dict[str, Any]) -> tuple[ActionScaler, ContextScaler]:
    """The inverse of ``scalers_to_meta``; a missing entry raises KeyError."""
    return (
        ActionScaler(np.asarray(meta["action_low"]), np.asarray(meta["action_high"])),
        ContextScaler.from_lists(meta["context_mean"], meta["context_std"]),
    )


@dataclass(frozen=True)
class LabelledActions:
    """On-target (solution path) and off-target (rest of the tree) (action, context) pairs.

    Contexts have shape (n, *context_shape); a problem without context has context_shape (0,).
    ``on_omegas``/``off_omegas`` (n, omega size), where known, are the problem parameters of each
    row's episode (what an omega-conditioned importance ratio conditions on).
    """

    on_actions: np.ndarray
    on_contexts: np.ndarray
    off_actions: np.ndarray
    off_contexts: np.ndarray
    on_omegas: np.ndarray | None = None
    off_omegas: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name, a, c in (("on", self.on_actions, self.on_contexts), ("off", self.off_actions, self.off_contexts)):
            if a.ndim != 2 or len(c) != len(a):
                raise ValueError(f"{name}-target actions {a.shape} and contexts {c.shape} do not line up")
        if (
            self.on_actions.shape[1] != self.off_actions.shape[1]
            or self.on_contexts.shape[1:] != self.off_contexts.shape[1:]
        ):
            raise ValueError("on- and off-target samples differ in action or context shape")

    @classmethod
    def without_context(cls, on: np.ndarray, off: np.ndarray) -> LabelledActions:
        return cls(on, np.zeros((len(on), 0)), off, np.zeros((len(off), 0)))

    @property
    def n_on(self) -> int:
        return len(self.on_actions)

    @property
    def n_off(self) -> int:
        return len(self.off_actions)

    @property
    def context_shape(self) -> tuple[int, ...]:
        return tuple(self.on_contexts.shape[1:])


@dataclass(frozen=True)
class LabelledDraws:
    """Every action the experience's searches drew, with its context and whether it was
    feasible; ``episode`` (n,) numbers each draw's episode, for splits that hold out whole episodes."""

    actions: np.ndarray  # (n, action_dim)
    contexts: np.ndarray  # (n, *context_shape)
    feasible: np.ndarray  # (n,) bool
    episode: np.ndarray  # (n,) int

    def __post_init__(self) -> None:
        n = len(self.actions)
        if self.actions.ndim != 2 or any(len(a) != n for a in (self.contexts, self.feasible, self.episode)):
            raise ValueError(
                f"draws' actions {self.actions.shape}, contexts {self.contexts.shape}, feasible "
                f"{self.feasible.shape} and episode {self.episode.shape} do not line up"
            )

    def __len__(self) -> int:
        return len(self.actions)
