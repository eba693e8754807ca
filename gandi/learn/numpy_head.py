"""A dense ``ConditionalNet`` in numpy: what a sampler's scorer runs at every node, where
torch's per-call overhead would cost more than the few small matrix products of the net; and
``ScaledNet``, a net on planner units that runs in numpy where it can."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from gandi.learn.nets import ConditionalNet, FlatContext
from gandi.plan.data import ActionScaler, ContextScaler

NUMPY_ACTIVATIONS: dict[type, Callable[[Any, np.ndarray], np.ndarray]] = {
    nn.ReLU: lambda m, h: np.maximum(h, 0.0),
    # max(h, slope * h) is LeakyReLU for 0 <= slope <= 1, and several times cheaper than np.where
    nn.LeakyReLU: lambda m, h: (
        np.maximum(h, m.negative_slope * h)
        if 0.0 <= m.negative_slope <= 1.0
        else np.where(h > 0.0, h, m.negative_slope * h)
    ),
    nn.Tanh: lambda m, h: np.tanh(h),
}


class DenseHead:
    """A dense ``ConditionalNet`` evaluated in numpy at one context for many actions. The
    context's part of the first layer is computed once per call, and a node's whole batch
    costs a few small matrix products instead of torch's per-call overhead."""

    def __init__(
        self, layers: list[tuple[np.ndarray, np.ndarray, Callable[[np.ndarray], np.ndarray]]], action_dim: int
    ):
        self.layers, self.action_dim = layers, action_dim
        first = layers[0][0]  # the first layer's action and context parts, transposed once (contiguous for BLAS)
        self._first_actions = np.ascontiguousarray(first[:, :action_dim].T)
        self._first_features = np.ascontiguousarray(first[:, action_dim:].T)
        self._rest = [(np.ascontiguousarray(w.T), b, act) for w, b, act in layers[1:]]

    @classmethod
    def of(cls, net: ConditionalNet) -> DenseHead | None:
        """The numpy form of ``net``, or None when its context encoder is not a flattening (conv)."""
        if not isinstance(net.context, FlatContext):
            return None
        modules = list(net.head)
        layers = []
        for i in range(0, len(modules), 2):
            linear, act = modules[i], modules[i + 1] if i + 1 < len(modules) else None
            if not isinstance(linear, nn.Linear) or (act is not None and type(act) not in NUMPY_ACTIVATIONS):
                return None
            numpy_act = (lambda h: h) if act is None else functools.partial(NUMPY_ACTIVATIONS[type(act)], act)
            layers.append((linear.weight.detach().cpu().numpy(), linear.bias.detach().cpu().numpy(), numpy_act))
        return cls(layers, net.spec.in_dim)

    def many(self, actions: np.ndarray, features: np.ndarray) -> np.ndarray:
        """The net's output (m, n) for ``actions`` (m, n, action_dim) at m contexts' ``features`` (m, f)."""
        m, n = actions.shape[:2]
        b, act = self.layers[0][1:]
        h = actions.reshape(m * n, -1) @ self._first_actions
        h = act((h.reshape(m, n, -1) + (features @ self._first_features + b)[:, None, :]).reshape(m * n, -1))
        for w_t, b, act in self._rest:
            h = act(h @ w_t + b)
        return h[:, 0].reshape(m, n)


@dataclass
class ScaledNet:
    """A ``ConditionalNet`` on planner units: actions in their box (mapped to [-1, 1]) and raw
    contexts (standardised), many actions per context. ``inputs`` scales once, so that two nets
    on the same scalers (sir's ratio and its feasibility model) share the work; ``outputs`` runs
    the net in numpy where it is dense (``DenseHead``), else in torch."""

    net: ConditionalNet
    scaler: ActionScaler
    context_scaler: ContextScaler
    device: str = "cpu"

    def __post_init__(self) -> None:
        self.dense = DenseHead.of(self.net)

    def shares_scalers(self, other: ScaledNet) -> bool:
        return self.scaler is other.scaler and self.context_scaler is other.context_scaler

    def inputs(self, contexts: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(actions (m, n, d) in [-1, 1] as float32, contexts (m, ...) standardised)."""
        return self.scaler.to_unit(actions).astype(np.float32), self.context_scaler.apply(contexts)

    @torch.no_grad()
    def outputs(self, unit: np.ndarray, scaled: np.ndarray) -> np.ndarray:
        """The net's output, shape (m, n), float64, at ``inputs``' values."""
        m, n = unit.shape[:2]
        if self.dense is not None:
            return self.dense.many(unit, scaled.reshape(m, -1).astype(np.float32)).astype(np.float64)
        device = torch.device(self.device)
        a = torch.as_tensor(unit.reshape(m * n, -1), device=device)
        c = torch.as_tensor(np.ascontiguousarray(np.repeat(scaled, n, axis=0), dtype=np.float32), device=device)
        return self.net(a, c).squeeze(1).cpu().numpy().astype(np.float64).reshape(m, n)
