"""Network architectures for D(a, c), G(z, c) and w(a, c).

Every net takes a main input x (an action, or noise for G) and a context c. The context
encoder turns c into a feature vector that is concatenated with x before the dense head:

* ``dense``: c is flattened (it may be empty); 3 dense layers (two hidden + output).
* ``conv``: c is a matrix (objects x pose dims), read by the appendix's stack: conv 2x2
  stride 2x1 (256 filters), max-pool 2x1, repeated, then two conv 3x1 (256 filters).
  Heads: 32-256-32 for D, 32-32-32 for G and w.

Initialisation (``init``): ``torch`` (PyTorch's defaults) or ``glorot`` (Glorot-uniform
weights, zero biases: the defaults of Keras, which the paper used).

Outputs are linear. D's output is a logit: the sigmoid of the paper's D lives inside the
loss (``binary_cross_entropy_with_logits``), which is the same model, computed stably.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from gandi.errors import ConfigError

ACTIVATIONS = {"relu": nn.ReLU, "leaky_relu": lambda: nn.LeakyReLU(0.2), "tanh": nn.Tanh}
INITS = ("torch", "glorot")


@dataclass(frozen=True)
class NetSpec:
    """Everything needed to rebuild a net from a checkpoint (plain types only)."""

    kind: str  # "dense" | "conv"
    in_dim: int  # size of x: action dim for D and w, noise dim for G
    out_dim: int
    context_shape: tuple[int, ...]
    hidden: tuple[int, ...]
    activation: str = "relu"
    conv_filters: int = 256
    init: str = "torch"  # only used when a net is built fresh; a checkpoint's weights replace it

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "in_dim": self.in_dim,
            "out_dim": self.out_dim,
            "context_shape": list(self.context_shape),
            "hidden": list(self.hidden),
            "activation": self.activation,
            "conv_filters": self.conv_filters,
            "init": self.init,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "NetSpec":
        return cls(
            kind=d["kind"],
            in_dim=int(d["in_dim"]),
            out_dim=int(d["out_dim"]),
            context_shape=tuple(int(s) for s in d["context_shape"]),
            hidden=tuple(int(h) for h in d["hidden"]),
            activation=d.get("activation", "relu"),
            conv_filters=int(d.get("conv_filters", 256)),
            init=d.get("init", "torch"),
        )


def _activation(name: str) -> nn.Module:
    if name not in ACTIVATIONS:
        raise ConfigError(f"unknown activation {name!r}; choose one of {sorted(ACTIVATIONS)}")
    return ACTIVATIONS[name]()


class FlatContext(nn.Module):
    """Flattens the context; an empty context (shape (0,)) gives zero features."""

    def __init__(self, context_shape: tuple[int, ...]):
        super().__init__()
        self.out_dim = math.prod(context_shape)

    def forward(self, c: torch.Tensor) -> torch.Tensor:
        return c.reshape(c.shape[0], -1)


class ConvContext(nn.Module):
    """The appendix's conv stack over a (rows x cols) context matrix, e.g. objects x pose.

    Padding keeps the column count (Keras ``same``): the stack works for any matrix with
    at least one row, including 2-column (x, y) poses.
    """

    def __init__(self, context_shape: tuple[int, ...], filters: int, activation: str):
        super().__init__()
        if len(context_shape) != 2 or min(context_shape) < 1:
            raise ConfigError(
                f"arch=conv needs a matrix context (rows x cols); domain.context_shape is "
                f"{list(context_shape)}: use arch=dense for this domain"
            )
        rows, cols = context_shape
        self.conv1 = nn.Conv2d(1, filters, kernel_size=(2, 2), stride=(2, 1))
        self.conv2 = nn.Conv2d(filters, filters, kernel_size=(2, 2), stride=(2, 1))
        self.conv3 = nn.Conv2d(filters, filters, kernel_size=(3, 1), padding=(1, 0))
        self.conv4 = nn.Conv2d(filters, filters, kernel_size=(3, 1), padding=(1, 0))
        self.act = _activation(activation)
        with torch.no_grad():
            self.out_dim = int(self._features(torch.zeros(1, rows, cols)).shape[1])

    @staticmethod
    def _same_2x2(h: torch.Tensor) -> torch.Tensor:
        # pad rows to even and one column on the right, so a 2x2/stride-2x1 conv keeps cols
        return F.pad(h, (0, 1, 0, h.shape[-2] % 2))

    def _features(self, c: torch.Tensor) -> torch.Tensor:
        h = c.unsqueeze(1)
        h = self.act(self.conv1(self._same_2x2(h)))
        h = F.max_pool2d(h, kernel_size=(2, 1), ceil_mode=True)
        h = self.act(self.conv2(self._same_2x2(h)))
        h = F.max_pool2d(h, kernel_size=(2, 1), ceil_mode=True)
        h = self.act(self.conv3(h))
        h = self.act(self.conv4(h))
        return h.flatten(1)

    def forward(self, c: torch.Tensor) -> torch.Tensor:
        # Rows often share a context (a planner node's k samples; an episode's actions all see
        # its omega), and the conv stack is the costly part: encode each distinct context once.
        if c.shape[0] > 1:
            unique, inverse = torch.unique(c.reshape(c.shape[0], -1), dim=0, return_inverse=True)
            if len(unique) < c.shape[0]:
                return self._features(unique.reshape(-1, *c.shape[1:]))[inverse]
        return self._features(c)


# The architecture registry (``arch.kind``): how each kind encodes the context. A new kind is
# an encoder module with ``out_dim`` plus an entry here and a conf/arch file.
CONTEXT_ENCODERS: dict[str, Callable[[NetSpec], nn.Module]] = {
    "dense": lambda spec: FlatContext(spec.context_shape),
    "conv": lambda spec: ConvContext(spec.context_shape, spec.conv_filters, spec.activation),
}


class ConditionalNet(nn.Module):
    """f(x, c): context encoder, concatenation with x, dense head, linear output."""

    def __init__(self, spec: NetSpec):
        super().__init__()
        self.spec = spec
        if spec.kind not in CONTEXT_ENCODERS:
            raise ConfigError(f"arch.kind: must be one of {list(CONTEXT_ENCODERS)} (got {spec.kind!r})")
        self.context = CONTEXT_ENCODERS[spec.kind](spec)
        layers: list[nn.Module] = []
        width = spec.in_dim + self.context.out_dim
        for h in spec.hidden:
            layers += [nn.Linear(width, h), _activation(spec.activation)]
            width = h
        layers.append(nn.Linear(width, spec.out_dim))
        self.head = nn.Sequential(*layers)
        if spec.init not in INITS:
            raise ConfigError(f"arch.init: must be one of {list(INITS)} (got {spec.init!r})")
        if spec.init == "glorot":
            for m in self.modules():
                if isinstance(m, (nn.Linear, nn.Conv2d)):
                    nn.init.xavier_uniform_(m.weight)
                    nn.init.zeros_(m.bias)

    def check_context(self, c: torch.Tensor, batch: int) -> None:
        expected = (batch, *self.spec.context_shape)
        if tuple(c.shape) != expected:
            raise ValueError(
                f"context has shape {tuple(c.shape)}, expected {expected} "
                f"(batch, *domain.context_shape={list(self.spec.context_shape)})"
            )

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        return self.forward_encoded(x, self.context(c) if self.context.out_dim else None)

    def forward_encoded(self, x: torch.Tensor, features: torch.Tensor | None) -> torch.Tensor:
        """f(x, c) from c's features ``self.context(c)`` (None for an empty context)."""
        if features is None:
            return self.head(x)
        return self.head(torch.cat([x, features], dim=1))


@dataclass(frozen=True)
class ArchConfig:
    """The three nets' shapes for one domain, from the ``arch`` config group."""

    kind: str
    noise_dim: int
    d_hidden: tuple[int, ...]
    g_hidden: tuple[int, ...]
    w_hidden: tuple[int, ...]
    activation: str = "relu"
    d_activation: str = "relu"
    conv_filters: int = 256
    init: str = "torch"

    def discriminator(self, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
        return NetSpec(self.kind, action_dim, 1, tuple(context_shape), self.d_hidden,
                       self.d_activation, self.conv_filters, self.init)

    def generator(self, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
        return NetSpec(self.kind, self.noise_dim, action_dim, tuple(context_shape),
                       self.g_hidden, self.activation, self.conv_filters, self.init)

    def ratio(self, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
        return NetSpec(self.kind, action_dim, 1, tuple(context_shape), self.w_hidden,
                       self.activation, self.conv_filters, self.init)
