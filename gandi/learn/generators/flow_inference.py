"""The flow's inverse without zuko's per-call objects: ``BoxFlow.inverse`` in numpy.

A zuko flow builds its distribution, its transforms and their spline knots at every call, and
an autoregressive inverse runs the conditioner once per feature with many small torch
operations: milliseconds per call however few the rows, where the planner calls once per node.
``LeanInverse`` computes the same function from a snapshot of the weights (float32, masks
folded in): per transform, last to first, the features in their autoregressive order, each
hidden unit of the conditioner computed once, at the first pass that knows its inputs, and only
the outputs the pass's features need; then x = tanh(y).

The math is zuko's (1.6, ``zuko.transforms.MonotonicRQSTransform`` and
``MonotonicAffineTransform``, ``zuko.flows.autoregressive.MaskedAutoregressiveTransform``,
``zuko.flows.gaussianization.ElementWiseTransform`` for one feature); ``from_flow`` refuses a
flow built otherwise (``UnsupportedFlow``) rather than compute something else. Results agree with
zuko's to float32 rounding, not bit for bit.
"""

from __future__ import annotations

import functools
import inspect
import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn
from zuko.flows.autoregressive import MaskedAutoregressiveTransform
from zuko.flows.gaussianization import ElementWiseTransform
from zuko.lazy import LazyComposedTransform
from zuko.nn import Linear as ZukoLinear
from zuko.nn import MaskedLinear
from zuko.transforms import MonotonicAffineTransform, MonotonicRQSTransform

Array = np.ndarray


class FlowSizes(Protocol):
    @property
    def action_dim(self) -> int: ...

    @property
    def context_dim(self) -> int: ...


class BoxFlowLike(Protocol):
    """What ``from_flow`` reads of a ``gandi.learn.generators.flow.BoxFlow`` (which imports this module)."""

    @property
    def spec(self) -> FlowSizes: ...

    @property
    def flow(self) -> Any: ...  # the zuko flow


class UnsupportedFlow(ValueError):
    """The flow has a part ``LeanInverse`` does not reproduce; use zuko's inverse for it."""


def _default(fn: object, name: str) -> float:
    return float(inspect.signature(fn).parameters[name].default)  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class Spline:
    """zuko's monotonic rational-quadratic spline on [-bound, bound], identity outside."""

    bins: int
    bound: float
    slope: float
    _clip: Array = field(init=False, repr=False)
    _sums: Array = field(init=False, repr=False)
    _ends: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        K, inv_log = self.bins, 1.0 / math.log(self.slope)
        # the soft clip's scale per parameter: zuko's w / (1 + |2w / log slope|), d / (1 + |d / log slope|)
        clip = np.concatenate([np.full(2 * K, 2.0 * inv_log), np.full(K - 1, inv_log)]).astype(np.float32)
        # exp(parameters) @ sums, plus ends, gives rows (3, K + 1): the cumulative sums of the widths'
        # and the heights' exponentials (0 first, their total last), and the knots' derivatives
        sums = np.zeros((3 * K - 1, 3, K + 1), dtype=np.float32)
        for i in range(K):
            sums[i, 0, i + 1 :] = sums[K + i, 1, i + 1 :] = 1.0
        for i in range(K - 1):
            sums[2 * K + i, 2, i + 1] = 1.0
        ends = np.zeros((3, K + 1), dtype=np.float32)
        ends[2, 0] = ends[2, K] = 1.0  # the outer knots' derivatives
        object.__setattr__(self, "_clip", clip)
        object.__setattr__(self, "_sums", sums.reshape(3 * K - 1, -1))
        object.__setattr__(self, "_ends", ends.reshape(-1))

    @property
    def total(self) -> int:
        return 3 * self.bins - 1

    def inverse(self, y: Array, raw: Array) -> Array:
        """x with f(x) = y, y (m,) and the unconstrained (widths, heights, derivatives) (m, 3K-1)."""
        K, B = self.bins, self.bound
        # |u| < |log slope| after the soft clip, so the softmax's exp needs no max subtracted
        sums = np.exp(raw / (1.0 + np.abs(raw * self._clip))) @ self._sums
        sums += self._ends
        # the knots are zuko's B * (2 * cumsum(softmax) - 1): sums * (2B / total) - B
        to_w, to_h = (2.0 * B) / sums[:, K], (2.0 * B) / sums[:, 2 * K + 1]
        # zuko's bin, searchsorted(vertical knots, y) - 1, over the inner knots; the identity outside (-B, B)
        k = np.add.reduce(sums[:, K + 2 : 2 * K + 1] < ((y + B) / to_h)[:, None], axis=1, dtype=np.intp)
        w0, w1, h0, h1, d0, d1 = np.take(sums, _bin_offsets(len(y), K) + k[:, None]).T
        inside = np.abs(y) < B
        x0, dx = w0 * to_w - B, (w1 - w0) * to_w
        y0, dy = h0 * to_h - B, (h1 - h0) * to_h
        # zuko's root z = 2c / (-b - sqrt(b^2 - 4ac)) of the bin's quadratic, over dy and times dx
        s = dy / dx
        u = (y - y0) * inside
        b = d0 - (u / dy) * (d0 + d1 - s - s)
        root = b + np.sqrt(b * b + 4.0 * (s - b) * (u / dx))
        return np.where(inside, x0 + (u + u) / root, y)


@functools.lru_cache(maxsize=64)
def _bin_offsets(m: int, bins: int) -> Array:
    """Flat indices (m, 6) of bin 0's (x0, x1, y0, y1, d0, d1) sums in m rows of (3, bins + 1)."""
    width = 3 * (bins + 1)
    at = np.array([0, 1, bins + 1, bins + 2, 2 * bins + 2, 2 * bins + 3])
    offsets = np.arange(0, m * width, width)[:, None] + at
    offsets.flags.writeable = False
    return offsets


@dataclass(frozen=True, eq=False)
class Affine:
    """zuko's monotonic affine map exp(a) x + b, a soft-clipped by the minimum slope."""

    slope: float

    @property
    def total(self) -> int:
        return 2

    def inverse(self, y: Array, raw: Array) -> Array:
        """x with f(x) = y, y (m,) and (shift, unconstrained scale) (m, 2)."""
        shift, scale = raw[:, 0], raw[:, 1]
        log_scale = scale / (1.0 + np.abs(scale * np.float32(1.0 / math.log(self.slope))))
        return (y - shift) * np.exp(-log_scale)


Univariate = Spline | Affine


@dataclass(frozen=True, eq=False)
class Pass:
    """What one pass of an autoregressive inverse computes: the features of ``group``, from the
    hidden units that become computable at it (their inputs are known by then), each unit once."""

    group: int | Array  # the feature (or the features, where a pass computes several)
    first_x: Array | None  # (d, u1) the first layer's weights from the features to its new units
    units: tuple[tuple[int, int], ...]  # per hidden layer, the [start, stop) of its new units
    hidden: tuple[tuple[Array, Array], ...]  # per later hidden layer, (weights (known, new), bias)
    out: tuple[Array, Array]  # the output layer's weights (known units, g * total) for the group, bias


@dataclass(frozen=True, eq=False)
class Step:
    """One transform's inverse: its conditioner's masked MLP (masks folded into the weights,
    hidden units sorted by the pass they become computable at, float32), run pass by pass; or
    constant parameters for one feature without context."""

    passes: tuple[Pass, ...]
    first_c: Array | None  # (context, h1) the first layer's context part (None: no context)
    first_b: Array  # (h1,)
    widths: tuple[int, ...]  # the hidden layers' sizes
    constant: Array | None  # (d, total) the parameters of a conditioner without inputs
    univariate: Univariate

    def inverse(self, y: Array, c: Array | None) -> Array:
        """x with T(x | c) = y for rows y (n, d), c (n, context) or None."""
        n, total = len(y), self.univariate.total
        if self.constant is not None:
            raw = np.broadcast_to(self.constant, (n, *self.constant.shape)).reshape(-1, total)
            return self.univariate.inverse(y.reshape(-1), raw).reshape(y.shape)
        if c is None or self.first_c is None:
            first = np.broadcast_to(self.first_b, (n, len(self.first_b)))
        else:
            first = c @ self.first_c + self.first_b
        hs = [np.empty((n, w), dtype=np.float32) for w in self.widths]
        x = np.zeros_like(y)  # features not yet computed are 0 (their weights to the new units are)
        for p in self.passes:
            (start, stop), *later = p.units
            if stop > start:
                pre = first[:, start:stop] if p.first_x is None else first[:, start:stop] + x @ p.first_x
                hs[0][:, start:stop] = np.maximum(pre, 0.0)
            for i, ((w, b), (start, stop)) in enumerate(zip(p.hidden, later)):
                if stop > start:
                    hs[i + 1][:, start:stop] = np.maximum(hs[i][:, : len(w)] @ w + b, 0.0)
            w_out, b_out = p.out
            raw = (hs[-1][:, : len(w_out)] @ w_out + b_out).reshape(-1, total)
            xs = self.univariate.inverse(y[:, p.group].reshape(-1), raw)
            x[:, p.group] = xs if isinstance(p.group, int) else xs.reshape(n, -1)
        return x


def _float32(t: torch.Tensor) -> Array:
    return np.array(t.detach().cpu().numpy(), dtype=np.float32)


def _univariate(transform: Any) -> Univariate:
    fn = transform.univariate
    keywords = dict(fn.keywords) if isinstance(fn, functools.partial) else {}
    base = fn.func if isinstance(fn, functools.partial) else fn
    if isinstance(fn, functools.partial) and fn.args:
        raise UnsupportedFlow(f"positional arguments to the univariate transform: {fn}")
    shapes = [tuple(s) for s in transform.shapes]
    if base is MonotonicRQSTransform and set(keywords) <= {"slope", "bound"}:
        bins = shapes[0][0] if shapes and shapes[0] else 0
        if shapes != [(bins,), (bins,), (bins - 1,)]:
            raise UnsupportedFlow(f"spline parameter shapes {shapes}")
        bound = float(keywords.get("bound", _default(MonotonicRQSTransform, "bound")))
        return Spline(bins, bound, float(keywords.get("slope", _default(MonotonicRQSTransform, "slope"))))
    if base is MonotonicAffineTransform and set(keywords) <= {"slope"} and shapes == [(), ()]:
        return Affine(float(keywords.get("slope", _default(MonotonicAffineTransform, "slope"))))
    raise UnsupportedFlow(f"univariate transform {fn} with parameter shapes {shapes}")


def _layers(mlp: Any) -> list[tuple[Array, Array, Array]]:
    """(weight (out, in) with its mask applied, the mask, bias) per layer of a ReLU MLP, or UnsupportedFlow."""
    if not isinstance(mlp, nn.Sequential):
        raise UnsupportedFlow(f"conditioner {type(mlp).__name__}")
    modules: list[Any] = list(mlp)
    if len(modules) % 2 == 0:
        raise UnsupportedFlow("conditioner ends in an activation")
    layers = []
    for i, layer in enumerate(modules):
        if i % 2 == 1:
            if type(layer) is not nn.ReLU:
                raise UnsupportedFlow(f"conditioner activation {layer} (ReLU only)")
            continue
        if isinstance(layer, MaskedLinear):
            mask = layer.mask.cpu().numpy().astype(bool)
        elif type(layer) is ZukoLinear and layer.weight.dim() == 2:
            mask = np.ones(layer.weight.shape, dtype=bool)
        else:
            raise UnsupportedFlow(f"conditioner layer {layer}")
        if layer.bias is None:
            raise UnsupportedFlow("conditioner layer without bias")
        layers.append((_float32(layer.weight) * mask, mask, _float32(layer.bias)))
    return layers


def _stages(masks: list[Array], feature_pass: Array, context: int) -> list[Array]:
    """The pass at which each hidden unit becomes computable: one after the last pass that
    computes a feature it depends on (through the masks), 0 where it sees the context alone."""
    seen = np.concatenate([feature_pass + 1, np.zeros(context, dtype=int)])
    stages = []
    for mask in masks:
        seen = np.where(mask, seen[None, :], 0).max(axis=1, initial=0)
        stages.append(seen)
    return stages


def _step(transform: Any, features: int, context: int) -> Step:
    univariate = _univariate(transform)
    total = univariate.total
    if total != transform.total:
        raise UnsupportedFlow(f"{transform.total} parameters per feature, expected {total}")
    if isinstance(transform, ElementWiseTransform):
        if context == 0:
            constant = np.concatenate([_float32(p).reshape(features, -1) for p in transform.phi], axis=1)
            return Step((), None, np.zeros(0, dtype=np.float32), (), constant, univariate)
        layers, seen, feature_pass = _layers(transform.hyper), 0, np.zeros(features, dtype=int)
    elif isinstance(transform, MaskedAutoregressiveTransform):
        if transform.order is None:
            raise UnsupportedFlow("an autoregressive transform built from an adjacency matrix")
        order = transform.order.cpu().numpy()
        values = np.unique(order)
        if len(values) > transform.passes:
            raise UnsupportedFlow(f"{len(values)} feature groups in {transform.passes} passes")
        layers, seen, feature_pass = _layers(transform.hyper), features, np.searchsorted(values, order)
    else:
        raise UnsupportedFlow(f"transform {type(transform).__name__}")
    if len(layers) < 2 or layers[0][0].shape[1] != seen + context or layers[-1][0].shape[0] != features * total:
        raise UnsupportedFlow(f"conditioner of {len(layers)} layers on {layers[0][0].shape[1]} inputs")
    *hidden, (w_out, mask_out, b_out) = layers
    stages = _stages([mask for _, mask, _ in hidden], feature_pass[:seen], context)
    sort = [np.argsort(stage, kind="stable") for stage in stages]
    # hidden units sorted by stage: (weights (in, out), bias), the inputs sorted as the previous layer's units
    w1, _, b1 = hidden[0]
    w1 = w1[sort[0]].T
    later = [(w[sort[i + 1]][:, sort[i]].T, b[sort[i + 1]]) for i, (w, _, b) in enumerate(hidden[1:])]
    w_out = w_out[:, sort[-1]].T
    passes = []
    for p in range(int(feature_pass.max()) + 1):
        group = np.flatnonzero(feature_pass == p)
        bounds = [(int(np.sum(stage < p)), int(np.sum(stage <= p))) for stage in stages]
        rows = (group[:, None] * total + np.arange(total)).reshape(-1)
        known = bounds[-1][1]
        if mask_out[rows][:, stages[-1] > p].any():
            raise UnsupportedFlow("an output depends on units the pass cannot compute yet")
        start, stop = bounds[0]
        first_x = np.ascontiguousarray(w1[:seen, start:stop]) if seen and p > 0 else None
        blocks = tuple(
            (
                np.ascontiguousarray(w[: bounds[i][1], bounds[i + 1][0] : bounds[i + 1][1]]),
                b[bounds[i + 1][0] : bounds[i + 1][1]],
            )
            for i, (w, b) in enumerate(later)
        )
        out = (np.ascontiguousarray(w_out[:known, rows]), b_out[rows])
        index = int(group[0]) if len(group) == 1 else group
        passes.append(Pass(index, first_x, tuple(bounds), blocks, out))
    first_c = np.ascontiguousarray(w1[seen:]) if context else None
    widths = tuple(len(stage) for stage in stages)
    return Step(tuple(passes), first_c, b1[sort[0]], widths, None, univariate)


@dataclass(frozen=True, eq=False)
class LeanInverse:
    """``BoxFlow.inverse`` in numpy, on CPU, from a snapshot of the flow's weights taken by
    ``from_flow``: later changes to the flow's weights do not reach it (build it again)."""

    action_dim: int
    context_dim: int
    steps: tuple[Step, ...]  # the flow's transforms, first to last

    @classmethod
    def from_flow(cls, flow: BoxFlowLike) -> LeanInverse:
        """The lean copy of ``flow``; ``UnsupportedFlow`` for a flow zuko builds otherwise."""
        d, context = flow.spec.action_dim, flow.spec.context_dim
        composed = flow.flow.transform
        if not isinstance(composed, LazyComposedTransform):
            raise UnsupportedFlow(f"flow transform {type(composed).__name__}")
        with torch.no_grad():
            steps = tuple(_step(t, d, context) for t in composed.transforms)
        return cls(d, context, steps)

    def __call__(self, z: Array, context: Array | None) -> Array:
        """Base noise z (n, d) to actions in the unit box (float32), one per context row
        (contexts (n, ...), flattened; ignored by a flow without context)."""
        y = np.asarray(z, dtype=np.float32)
        c = None
        if self.context_dim > 0:
            assert context is not None, "this flow needs a context per row"
            c = np.asarray(context, dtype=np.float32).reshape(len(y), self.context_dim)
        for step in reversed(self.steps):
            y = step.inverse(y, c)
        return np.clip(np.tanh(y), -1.0, 1.0)
