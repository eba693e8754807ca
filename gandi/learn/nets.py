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
from collections.abc import Callable, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from gandi.core.errors import ConfigError
from gandi.core.tables import MirroredTable
from gandi.learn.options import CONTEXT_KINDS, NetSpec

# each of gandi.learn.options.ACTIVATIONS, built (NetSpec checked the name)
ACTIVATION_MODULES: dict[str, Callable[[], nn.Module]] = {
    "relu": nn.ReLU,
    "leaky_relu": lambda: nn.LeakyReLU(0.2),
    "tanh": nn.Tanh,
}


def _activation(name: str) -> nn.Module:
    return ACTIVATION_MODULES[name]()


Weights = dict[str, torch.Tensor]


class FlatContext(nn.Module):
    """Flattens the context; an empty context (shape (0,)) gives zero features."""

    out_dim: int

    def __init__(self, context_shape: tuple[int, ...]):
        super().__init__()
        self.context_dims = len(context_shape)
        self.out_dim = math.prod(context_shape)

    def forward(self, c: torch.Tensor) -> torch.Tensor:
        return self.forward_with(c, {})

    def forward_with(self, c: torch.Tensor, weights: Weights) -> torch.Tensor:
        """The features of c (..., B, *context_shape) -> (..., B, out_dim); no weights."""
        return c.flatten(-self.context_dims) if self.context_dims else c.unsqueeze(-1)


DISTINCT_PAIRWISE_MAX = 256  # batches up to this size find their distinct contexts by pairwise comparison


def distinct_rows(c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, int]:
    """The distinct rows of each batch of c (..., B, D): (first, inverse, count).

    ``first`` (..., count) indexes each distinct row's first occurrence, in order (a batch with
    fewer distinct rows than ``count`` repeats some of its rows at the end); ``inverse`` (..., B)
    is each row's position in ``first``, so ``c.gather(first)[inverse]`` is c again."""
    b = c.shape[-2]
    same = (c.unsqueeze(-2) == c.unsqueeze(-3)).all(-1)  # (..., B, B)
    same |= torch.eye(b, dtype=torch.bool, device=c.device)  # a row with a NaN is still itself
    earliest = same.to(torch.uint8).argmax(-1)  # the first row equal to each row
    is_first = earliest == torch.arange(b, device=c.device)
    rank = is_first.cumsum(-1) - 1
    inverse = rank.gather(-1, earliest)
    count = int(is_first.sum(-1).max())
    first = torch.argsort((~is_first).to(torch.uint8), dim=-1, stable=True)[..., :count]
    return first, inverse, count


class _StackedLinear(torch.autograd.Function):
    """x (L, M, K) @ w (L, N, K)^T + b (L, N): L linear layers at once, as one batched product.

    Its backward writes w's gradient in w's own layout. Autograd's bmm backward writes it
    transposed, and reshaping it back into a conv kernel is a strided copy that costs about as
    much as the product (a fifth of a 3-seed conv step)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, w)
        return torch.baddbmm(b.unsqueeze(-2), x, w.transpose(-1, -2))

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, w = ctx.saved_tensors
        grad_x = torch.bmm(grad, w) if ctx.needs_input_grad[0] else None
        grad_w = torch.bmm(grad.transpose(-1, -2), x) if ctx.needs_input_grad[1] else None
        grad_b = grad.sum(-2) if ctx.needs_input_grad[2] else None
        return grad_x, grad_w, grad_b


def _kernel_span(size: int, starts: Sequence[int], length: int) -> range:
    """The kernel offsets, first to last, that read inside [0, length) from some window start."""
    used = [i for i in range(size) if any(0 <= start + i < length for start in starts)]
    return range(used[0], used[-1] + 1)


def conv_channels_last(
    h: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor, row_stride: int, pad: tuple[int, int, int, int]
) -> torch.Tensor:
    """``nn.Conv2d`` (column stride 1) on channels-last input, as one matrix product over the patches.

    h (..., N, rows, cols, in), weight (..., out, in, kh, kw) and bias (..., out) as ``nn.Conv2d``
    holds them, optionally stacked on leading axes; ``pad`` zeros (top, bottom, left, right).
    On the CPU, for contexts of a few rows and many filters, it is faster than mkldnn's
    convolutions, forward and backward (docs/benchmarks.md has the measurement)."""
    *lead, n, rows, cols, width = h.shape
    kh, kw = weight.shape[-2:]
    top, bottom, left, right = pad
    padded = F.pad(h, (0, 0, left, right, top, bottom))
    out_rows = (rows + top + bottom - kh) // row_stride + 1
    out_cols = cols + left + right - kw + 1
    # Kernel rows (columns) that meet only padding at every output position add zeros: skip them
    # (the 3x1 convs over a one-row map use one kernel row of three).
    kernel_rows = _kernel_span(kh, [r * row_stride - top for r in range(out_rows)], rows)
    kernel_cols = _kernel_span(kw, [c - left for c in range(out_cols)], cols)
    if len(kernel_rows) < kh or len(kernel_cols) < kw:
        weight = weight[..., kernel_rows.start : kernel_rows.stop, kernel_cols.start : kernel_cols.stop]
    patches = torch.stack(
        [
            padded[..., i : i + (out_rows - 1) * row_stride + 1 : row_stride, j : j + out_cols, :]
            for i in kernel_rows
            for j in kernel_cols
        ],
        dim=-1,
    )  # weight's (in, kh, kw) order
    k = width * len(kernel_rows) * len(kernel_cols)
    x = patches.reshape(-1, n * out_rows * out_cols, k)
    w = weight.reshape(-1, weight.shape[-4], k)
    y = torch.addmm(bias, x[0], w[0].t()) if not lead else _StackedLinear.apply(x, w, bias.reshape(-1, bias.shape[-1]))
    return y.reshape(*lead, n, out_rows, out_cols, -1)


def max_pool_rows(h: torch.Tensor) -> torch.Tensor:
    """Max-pool 2x1 over the rows of channels-last h (..., rows, cols, ch), ceil mode."""
    rows = h.shape[-3]
    pooled = torch.maximum(h[..., 0 : rows - 1 : 2, :, :], h[..., 1:rows:2, :, :])
    return torch.cat([pooled, h[..., rows - 1 :, :, :]], dim=-3) if rows % 2 else pooled


class ConvContext(nn.Module):
    """The appendix's conv stack over a (rows x cols) context matrix, e.g. objects x pose.

    Padding keeps the column count (Keras ``same``): the stack works for any matrix with
    at least one row, including 2-column (x, y) poses. The weights live in ``nn.Conv2d``
    modules; the forward is ``conv_channels_last``.
    """

    out_dim: int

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
            self.out_dim = int(self.features(torch.zeros(1, rows, cols), dict(self.named_parameters())).shape[-1])

    def features(self, c: torch.Tensor, weights: Weights) -> torch.Tensor:
        """Every row's features: c (..., N, rows, cols) -> (..., N, out_dim), in ``nn.Conv2d``'s
        (filter, row, col) order."""
        h = c.unsqueeze(-1)
        for name in ("conv1", "conv2"):  # 2x2 / stride 2x1: pad the rows to even and one column on the right
            h = self.act(
                conv_channels_last(h, weights[f"{name}.weight"], weights[f"{name}.bias"], 2, (0, h.shape[-3] % 2, 0, 1))
            )
            h = max_pool_rows(h)
        for name in ("conv3", "conv4"):
            h = self.act(conv_channels_last(h, weights[f"{name}.weight"], weights[f"{name}.bias"], 1, (1, 1, 0, 0)))
        return h.movedim(-1, -3).flatten(-3)

    def forward(self, c: torch.Tensor) -> torch.Tensor:
        return self.forward_with(c, dict(self.named_parameters()))

    def forward_with(self, c: torch.Tensor, weights: Weights) -> torch.Tensor:
        """The features of c (..., B, rows, cols) under ``weights`` (this module's names, optionally
        stacked on c's leading axes): (..., B, out_dim)."""
        # Rows often share a context (a planner node's k samples; an episode's actions all see
        # its omega), and the conv stack is the costly part: encode each distinct context once.
        b = c.shape[-3]
        if b < 2:
            return self.features(c, weights)
        flat = c.flatten(-2)
        if b > DISTINCT_PAIRWISE_MAX:  # pairwise comparison grows as B^2: sort instead
            if c.dim() > 3:
                return torch.stack(
                    [self.forward_with(ci, {k: w[i] for k, w in weights.items()}) for i, ci in enumerate(c)]
                )
            unique, inverse = torch.unique(flat, dim=0, return_inverse=True)
            if len(unique) == b:
                return self.features(c, weights)
            return self.features(unique.reshape(-1, *c.shape[-2:]), weights)[inverse]
        first, inverse, count = distinct_rows(flat)
        if count == b:
            return self.features(c, weights)
        lead = c.shape[:-3]
        picked = c.gather(-3, first.reshape(*lead, count, 1, 1).expand(*lead, count, *c.shape[-2:]))
        encoded = self.features(picked, weights)
        return encoded.gather(-2, inverse.unsqueeze(-1).expand(*inverse.shape, encoded.shape[-1]))


def _add_kind(kind: str, encoder: object) -> None:
    if kind not in CONTEXT_KINDS:
        CONTEXT_KINDS.append(kind)


# The architecture registry (``arch.kind``): how each kind encodes the context. A new kind is
# an encoder module with ``out_dim``, ``forward(c)`` and ``forward_with(c, weights)`` (the same
# features under given weights, optionally stacked on c's leading axes: ``gandi.learn.training.seed_batch``
# runs several seeds' encoders that way), plus an entry here and a conf/arch file. Each entry set
# or deleted here is in gandi.learn.options.CONTEXT_KINDS, the names the config check reads.
CONTEXT_ENCODERS: MirroredTable[Callable[[NetSpec], FlatContext | ConvContext]] = MirroredTable(
    {
        "dense": lambda spec: FlatContext(spec.context_shape),
        "conv": lambda spec: ConvContext(spec.context_shape, spec.conv_filters, spec.activation),
    },
    on_set=_add_kind,
    on_delete=CONTEXT_KINDS.remove,
)


class ConditionalNet(nn.Module):
    """f(x, c): context encoder, concatenation with x, dense head, linear output."""

    spec: NetSpec
    context: FlatContext | ConvContext
    head: nn.Sequential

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
        if spec.init == "glorot":
            for m in self.modules():
                if isinstance(m, (nn.Linear, nn.Conv2d)):
                    nn.init.xavier_uniform_(m.weight)
                    if m.bias is not None:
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
