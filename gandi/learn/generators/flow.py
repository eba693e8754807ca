"""A conditional normalizing flow sampler, fit by weighted maximum likelihood.

The flow models actions in the unit box [-1, 1]^d exactly: a zuko conditional flow (NSF by default,
or MAF) maps y to the base noise z ~ N(0, I), and x = tanh(y) maps y onto the box, so

    log p(x | c) = log p_flow(atanh(x) | c) - sum_i log(1 - x_i^2).

Rows at (or rounded onto) the box's faces are moved ``eps`` inside before atanh, which keeps
their log density finite; the density itself is that of the bijection tanh, so it integrates
to one over the box and every sample lies inside it. Training minimises the (row-weighted)
mean negative log-likelihood. ``FlowSampler`` plans with the trained flow: base noise from the
caller's numpy generator, pushed through the inverse transform (on CPU by
``gandi.learn.generators.flow_inference``'s numpy copy of it, which costs a fraction of zuko's per call).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
import zuko
from torch import nn

from gandi.core.errors import CheckpointError
from gandi.core.rng import Streams
from gandi.learn.generators.flow_inference import LeanInverse, UnsupportedFlow
from gandi.learn.generators.generator import repeated_context
from gandi.learn.options import FamilySettings, OptimSettings
from gandi.learn.settings import LearnSettings
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.learn.training.trainer import TrainModule
from gandi.plan.data import ActionScaler, ContextScaler, scalers_from_meta

FLOW_KINDS = ("nsf", "maf")


@dataclass(frozen=True)
class FlowSpec:
    """Everything needed to rebuild a flow from a checkpoint (plain types only)."""

    action_dim: int
    context_shape: tuple[int, ...]
    transforms: int = 3
    hidden: tuple[int, ...] = (64, 64)
    kind: str = "nsf"  # one of FLOW_KINDS
    bins: int = 8  # spline bins of an NSF; unused by a MAF
    eps: float = 1e-4  # how far inside the box's faces rows are moved before atanh

    def __post_init__(self) -> None:
        if self.kind not in FLOW_KINDS:
            raise ValueError(f"flow kind must be one of {list(FLOW_KINDS)} (got {self.kind!r})")
        if self.action_dim < 1 or self.transforms < 1 or self.bins < 2 or any(h < 1 for h in self.hidden):
            raise ValueError(f"flow sizes must be positive (got {self})")
        if not 0.0 < self.eps < 0.5:
            raise ValueError(f"flow eps must be in (0, 0.5) (got {self.eps})")

    @property
    def context_dim(self) -> int:
        """Size of the flattened context the conditioner sees."""
        return math.prod(self.context_shape)

    def to_dict(self) -> dict[str, Any]:
        return {
            "action_dim": self.action_dim,
            "context_shape": list(self.context_shape),
            "transforms": self.transforms,
            "hidden": list(self.hidden),
            "kind": self.kind,
            "bins": self.bins,
            "eps": self.eps,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FlowSpec:
        return cls(
            action_dim=int(d["action_dim"]),
            context_shape=tuple(int(s) for s in d["context_shape"]),
            transforms=int(d.get("transforms", 3)),
            hidden=tuple(int(h) for h in d.get("hidden", (64, 64))),
            kind=str(d.get("kind", "nsf")),
            bins=int(d.get("bins", 8)),
            eps=float(d.get("eps", 1e-4)),
        )


class BoxFlow(nn.Module):
    """A conditional density on [-1, 1]^d: a zuko flow on y, x = tanh(y)."""

    def __init__(self, spec: FlowSpec):
        super().__init__()
        self.spec = spec
        d, ctx, hidden = spec.action_dim, spec.context_dim, tuple(spec.hidden)
        self.flow: zuko.flows.Flow
        if spec.kind == "nsf":
            self.flow = zuko.flows.NSF(d, ctx, transforms=spec.transforms, bins=spec.bins, hidden_features=hidden)
        else:
            self.flow = zuko.flows.MAF(d, ctx, transforms=spec.transforms, hidden_features=hidden)

    def condition(self, context: torch.Tensor) -> torch.Tensor | None:
        """Contexts flattened per row; None for a flow without context."""
        return context.flatten(1) if self.spec.context_dim > 0 else None

    def log_prob(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """log p(x | c) per row, a density on the unit box."""
        bound = 1.0 - self.spec.eps
        x = x.clamp(-bound, bound)
        y = torch.atanh(x)
        return self.flow(self.condition(context)).log_prob(y) - torch.log1p(-x.square()).sum(dim=-1)

    def inverse(self, z: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """Base noise z (n, d) to actions in the unit box, one per context row."""
        y = self.flow(self.condition(context)).transform.inv(z)
        return torch.tanh(y).clamp(-1.0, 1.0)


def weighted_mean(values: torch.Tensor, weights: torch.Tensor | None, empty: str = "zero") -> torch.Tensor:
    """Mean of ``values``, weighted by ``weights`` (None: unweighted). Rows whose weights sum to 0
    (a batch of actions w_hat gives no weight) have no weighted mean: ``empty`` says what stands
    in, ``zero`` (a training batch that moves nothing) or ``unweighted`` (a held-out set, whose
    likelihood is then the rows' plain mean, the same at every epoch)."""
    if weights is None:
        return values.mean()
    weights = weights.reshape(-1).to(values.dtype)
    total = weights.sum()
    if empty == "unweighted" and not total > 0:
        return values.mean()
    # all-zero weights give 0 / tiny = 0 (the clamp only guards the division), with no host sync per step
    return (values * weights).sum() / total.clamp_min(torch.finfo(values.dtype).tiny)


class FlowModule(TrainModule):
    """A ``BoxFlow`` trained on (action, context[, weight]) batches by weighted maximum likelihood.

    One Adam with the ``optim`` preset's generator settings (``g_lr``, ``betas``). ``noise_seed``
    seeds the module's own generator, the noise ``sample`` draws when given none (None: torch's
    global one); training itself draws no noise.
    """

    def __init__(self, spec: FlowSpec, optim: OptimSettings, noise_seed: int | None = None):
        super().__init__()
        self.spec, self.optim = spec, optim
        self.flow = BoxFlow(spec)
        self.noise = None if noise_seed is None else torch.Generator().manual_seed(noise_seed)

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"flow": torch.optim.Adam(self.parameters(), lr=self.optim.g_lr, betas=self.optim.betas, foreach=True)}

    def nll(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """Negative log-likelihood per row, in the unit box."""
        return -self.flow.log_prob(x, context)

    def training_step(self, batch: Sequence[torch.Tensor], optimizers: dict) -> dict[str, torch.Tensor]:
        nll = self.nll(batch[0], batch[1])
        loss = weighted_mean(nll, batch[2] if len(batch) > 2 else None)
        opt = optimizers["flow"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {"loss": loss.detach(), "nll": nll.detach().mean()}

    def validation_step(self, batch: Sequence[torch.Tensor]) -> dict[str, float]:
        with torch.no_grad():
            nll = self.nll(batch[0], batch[1])
            return {"heldout_nll": float(weighted_mean(nll, batch[2] if len(batch) > 2 else None, "unweighted"))}

    def export_weights(self) -> dict[str, Any]:
        return {"flow": self.flow.state_dict(), "flow_spec": self.spec.to_dict()}

    def random_generators(self) -> dict[str, torch.Generator]:
        return {} if self.noise is None else {"noise": self.noise}

    @torch.no_grad()
    def sample(self, context: torch.Tensor, noise: torch.Generator | None = None) -> torch.Tensor:
        """One normalised action per context row, z ~ N(0, I) from ``noise`` (None: the module's own)."""
        generator = noise if noise is not None else self.noise
        z = torch.randn(context.shape[0], self.spec.action_dim, generator=generator).to(context.device)
        return self.flow.inverse(z, context)

    def planning_sampler(
        self, scaler: ActionScaler, context_scaler: ContextScaler | None = None, device: str = "cpu"
    ) -> FlowSampler:
        """The trained flow as the sampler the planner draws from (it shares this module's flow)."""
        return FlowSampler(self.flow, scaler, context_scaler, device)


class FlowSampler:
    """Samples from a trained ``BoxFlow``, mapped back from [-1, 1] to the action box.

    Base noise comes from ``rng`` (numpy), so a call is reproducible from the caller's generator
    and does not touch torch's random state. Contexts are standardised with the training data's
    ``context_scaler`` before they reach the flow.

    On CPU, ``sample_batch`` runs ``lean``, a numpy copy of the flow's inverse
    (``gandi.learn.generators.flow_inference``) that snapshots the weights when the sampler is made: a flow
    trained further afterwards (``FlowModule.planning_sampler`` shares the module's) needs
    ``snapshot_weights``. Elsewhere, or for a flow the copy does not reproduce, it runs zuko's.
    ``log_prob`` always runs zuko's.
    """

    def __init__(
        self,
        flow: BoxFlow,
        scaler: ActionScaler,
        context_scaler: ContextScaler | None = None,
        device: str = "cpu",
        source: Path | None = None,
    ):
        if flow.spec.action_dim != scaler.dim:
            raise ValueError(f"flow has {flow.spec.action_dim} action dims, the action box {scaler.dim}")
        self.flow = flow.to(device).eval()
        self.scaler, self.device = scaler, torch.device(device)
        self.spec = flow.spec
        self.context_scaler = context_scaler
        self.source = source  # the checkpoint it was loaded from, where it was
        self.feasibility: Any = None  # the classifier saved beside it, loaded once where a run weighs it
        self._log_half_widths = float(np.log(0.5 * (scaler.high - scaler.low)).sum())
        self.lean: LeanInverse | None = None
        self.snapshot_weights()

    def snapshot_weights(self) -> None:
        """(Re)build ``lean`` from the flow's current weights (None off CPU or for a flow it
        does not reproduce)."""
        self.lean = None
        if self.device.type == "cpu":
            try:
                self.lean = LeanInverse.from_flow(self.flow)
            except UnsupportedFlow:
                pass

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu") -> FlowSampler:
        """Rebuild from an ``epoch_XXX.pt`` written with ``FlowModule.export_weights``."""
        ckpt = load_checkpoint(path, GENERATOR_FORMAT, map_location=device)
        try:
            flow = BoxFlow(FlowSpec.from_dict(ckpt["flow_spec"]))
            flow.load_state_dict(ckpt["flow"])
            scaler, context_scaler = scalers_from_meta(ckpt["meta"])
            return cls(flow, scaler, context_scaler, device, Path(path))
        except (KeyError, RuntimeError, TypeError, ValueError) as e:
            raise CheckpointError(f"{path}: flow weights do not load: {e}") from e

    @property
    def context_shape(self) -> tuple[int, ...]:
        return tuple(self.spec.context_shape)

    def _scaled(self, contexts: np.ndarray) -> np.ndarray:
        if self.context_scaler is not None:
            contexts = self.context_scaler.apply(contexts)
        return np.ascontiguousarray(contexts, dtype=np.float32)

    def _contexts(self, contexts: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(self._scaled(contexts), device=self.device)

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.sample_batch(repeated_context(context, self.context_shape, k), rng)

    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per context row: contexts of shape (n, *context_shape)."""
        if len(contexts) == 0:  # zuko's transforms do not take empty batches
            return np.zeros((0, self.scaler.dim))
        z = rng.standard_normal((len(contexts), self.spec.action_dim), dtype=np.float32)
        if self.lean is not None:
            return self.scaler.from_unit(self.lean(z, self._scaled(contexts)))
        with torch.no_grad():
            x = self.flow.inverse(torch.as_tensor(z, device=self.device), self._contexts(contexts))
        return self.scaler.from_unit(x.cpu().numpy())

    @torch.no_grad()
    def log_prob(self, actions: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """Log density of each row's action given its context, in the action box's units
        (-inf outside the box)."""
        u = self.scaler.to_unit(actions)
        if len(u) == 0:
            return np.zeros(0)
        x = torch.as_tensor(u, dtype=torch.float32, device=self.device)
        unit = self.flow.log_prob(x, self._contexts(contexts)).cpu().numpy().astype(float)
        inside = np.all(np.abs(u) <= 1.0, axis=1)
        return np.where(inside, unit - self._log_half_widths, -np.inf)


def flow_sampler(module: TrainModule, scaler: ActionScaler, context_scaler: ContextScaler, device: str) -> FlowSampler:
    """A trained ``FlowModule`` as the sampler it plans as (``TrainModuleFit.as_sampler``)."""
    return cast(FlowModule, module).planning_sampler(scaler, context_scaler, device)


def flow_module(settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> FlowModule:
    """The flow of the configured size (``model.flow_transforms``, ``model.flow_hidden``),
    trained with the ``optim`` preset."""
    options = settings.options_as(FamilySettings)
    spec = FlowSpec(action_dim, tuple(context_shape), options.flow_transforms, options.flow_hidden)
    return FlowModule(spec, settings.optim, noise_seed=Streams(settings.train.seed).gan_noise_seed())
