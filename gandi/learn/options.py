"""The learners' settings as plain dataclasses, each checked as it is built: the nets' shapes,
the optimiser, the ratio fit, the CVAE's and sir's own keys. Torch-free, so that the config
schema built from them (``gandi.config.schema``) and ``--help`` load without torch."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.errors import ConfigError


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
    def from_dict(cls, d: dict) -> NetSpec:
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
        return NetSpec(
            self.kind,
            action_dim,
            1,
            tuple(context_shape),
            self.d_hidden,
            self.d_activation,
            self.conv_filters,
            self.init,
        )

    def generator(self, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
        return NetSpec(
            self.kind,
            self.noise_dim,
            action_dim,
            tuple(context_shape),
            self.g_hidden,
            self.activation,
            self.conv_filters,
            self.init,
        )

    def ratio(self, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
        return NetSpec(
            self.kind, action_dim, 1, tuple(context_shape), self.w_hidden, self.activation, self.conv_filters, self.init
        )


@dataclass(frozen=True)
class GanOptim:
    """One optimiser preset (the ``optim`` config group)."""

    name: str
    d_lr: float
    g_lr: float
    betas: tuple[float, float]
    ema_decay: float | None  # None: no EMA

    def __post_init__(self) -> None:
        for key in ("d_lr", "g_lr"):
            if not getattr(self, key) > 0:
                raise ConfigError(f"optim.{key}: must be > 0 (got {getattr(self, key)})")
        if self.ema_decay is not None and not 0.0 <= self.ema_decay < 1.0:
            raise ConfigError(f"optim.ema_decay: must be in [0, 1) or null (got {self.ema_decay})")


@dataclass(frozen=True)
class RatioTraining:
    """Settings of the importance-ratio fit (``model.importance`` in the config)."""

    lr: float = 1.0
    max_epochs: int = 5000
    batches_per_epoch: int = 1  # 1 = full batch
    val_fraction: float = 0.2
    patience: int = 200
    alpha: float = 0.0  # RuLSIF's relative ratio p / (alpha p + (1 - alpha) q); 0: the paper's p/q
    clip_quantile: float | None = None  # cap w_hat at this quantile of its values on the pool; None: no cap
    min_ess_share: float = 0.05  # warn when w_hat's effective sample size is below this share of the pool
    context: str = "all"  # what w_hat conditions on: the sampler's context ("all") or the episode's omega only
    # None: the joint ratio, as the paper's; "node": w_hat divided by its mean over the actions
    # sampled at the same node (rows of one context), the conditional ratio p(a|s)/q(a|s) up to scale
    normalise: str | None = None
    # with normalise="node": a node's weights keep mean min(m, node_cap) instead of 1, m their
    # mean before normalising, so the joint ratio's state factor is bounded, not removed
    node_cap: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.val_fraction < 1.0:
            raise ConfigError(f"model.importance.val_fraction: must be in (0, 1) (got {self.val_fraction})")
        if not 0.0 <= self.alpha < 1.0:
            raise ConfigError(f"model.importance.alpha: must be in [0, 1) (got {self.alpha})")
        if self.clip_quantile is not None and not 0.0 < self.clip_quantile <= 1.0:
            raise ConfigError(f"model.importance.clip_quantile: must be in (0, 1] or null (got {self.clip_quantile})")
        if self.normalise not in (None, "node"):
            raise ConfigError(f"model.importance.normalise: must be null or 'node' (got {self.normalise!r})")
        if self.node_cap is not None:
            cap = self.node_cap
            if isinstance(cap, bool) or not isinstance(cap, (int, float)) or not np.isfinite(cap) or cap <= 0:
                raise ConfigError(f"model.importance.node_cap: must be a finite number > 0 or null (got {cap!r})")
            if self.normalise != "node":
                raise ConfigError(
                    "model.importance.node_cap: bounds the state factor that normalise=node removes, "
                    f"so it needs model.importance.normalise=node (got normalise={self.normalise!r})"
                )
        if self.context not in ("all", "omega"):
            raise ConfigError(f"model.importance.context: must be 'all' or 'omega' (got {self.context!r})")
        if not 0.0 <= self.min_ess_share <= 1.0:
            raise ConfigError(f"model.importance.min_ess_share: must be in [0, 1] (got {self.min_ess_share})")
        for key in ("max_epochs", "batches_per_epoch", "patience"):
            if int(getattr(self, key)) < 1:
                raise ConfigError(f"model.importance.{key}: must be >= 1 (got {getattr(self, key)})")


@dataclass(frozen=True)
class CVAESettings:
    """The CVAE's own settings (``model.*`` of conf/model/cvae.yaml)."""

    beta: float = 1.0  # weight of the KL term
    # Fixed std of the Gaussian decoder, in the normalised action space. Since only the decoder's
    # mean is sampled, this is the spread the model may leave unexplained by z: it must be well
    # below the data's own spread (in a linear CVAE the sampled variance is var - decoder_std^2,
    # and zero once decoder_std^2 >= var: "MSE + KL", decoder_std^2 = 0.5, collapses the toy's modes).
    decoder_std: float = 0.05

    def __post_init__(self) -> None:
        for key in ("beta", "decoder_std"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ConfigError(f"model.{key}: must be a number > 0 (got {value!r})")

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> CVAESettings:
        """From the model group's values (``name`` aside), refusing keys it does not have."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known - {"name"})
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: not a key of model=cvae; its keys are {', '.join(sorted(known))}")
        return cls(**{k: v for k, v in options.items() if k in known})


SELECT_MODES = ("sample", "top")
PROPOSALS = ("uniform", "generator")
DOMAIN_CONTEXTS = ("state", "omega")


@dataclass(frozen=True)
class SIRSettings:
    """The planning-time keys of ``model=sir`` (the ratio's own are ``model.importance``)."""

    candidates: int = 8  # M: uninformed candidates per returned action
    temperature: float = 1.0  # tau: draw proportional to w_hat ** (1 / tau); lower is greedier
    select: str = "sample"  # sample: k drawn without replacement by weight; top: the k highest
    proposal: str = "uniform"  # where the candidates come from: the domain's uninformed sampler, or a generator
    generator: str | None = None  # proposal=generator: a trained generator's epoch_XXX.pt (same domain and context)
    domain_context: str = "state"  # the domain.context this model asks for (bin packing, stow)
    staged: bool = True  # with a StagedSampler: score first-stage candidates, complete the chosen only
    # a node's next expansions whose candidates one net call draws and scores; None: as many as the
    # search has expanded a node on average so far, at most AUTO_EXPANSIONS_CAP
    expansions_per_call: int | None = None
    # set the temperature at fit time so that the ratio's mean effective share of a node's
    # candidates is this (gandi.learn.sharpness); None: use ``temperature``
    target_ess: float | None = None

    def __post_init__(self) -> None:
        for key in ("candidates", "expansions_per_call"):
            c = getattr(self, key)
            if (c is not None or key == "candidates") and (isinstance(c, bool) or not isinstance(c, int) or c < 1):
                raise ConfigError(
                    f"model.{key}: must be an integer >= 1{'' if key == 'candidates' else ' or null'} (got {c!r})"
                )
        t = self.temperature
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t) or t <= 0:
            raise ConfigError(f"model.temperature: must be a finite number > 0 (got {t!r})")
        e = self.target_ess
        if e is not None and (isinstance(e, bool) or not isinstance(e, (int, float)) or not 0 < e <= 1):
            raise ConfigError(f"model.target_ess: must be a number in (0, 1] or null (got {e!r})")
        if not isinstance(self.staged, bool):
            raise ConfigError(f"model.staged: must be true or false (got {self.staged!r})")
        if (self.proposal == "generator") != (self.generator is not None):
            raise ConfigError(
                "model.generator: a trained generator's checkpoint (epoch_XXX.pt) is needed with "
                f"model.proposal=generator, and read with it only (got proposal={self.proposal!r}, "
                f"generator={self.generator!r})"
            )
        if self.generator is not None and not Path(self.generator).is_file():
            raise ConfigError(f"model.generator: no such checkpoint file (got {self.generator!r})")
        for key, allowed in (("select", SELECT_MODES), ("proposal", PROPOSALS), ("domain_context", DOMAIN_CONTEXTS)):
            if getattr(self, key) not in allowed:
                raise ConfigError(f"model.{key}: must be one of {list(allowed)} (got {getattr(self, key)!r})")

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> SIRSettings:
        """From the model group's values (``name`` and ``importance`` aside), refusing keys it does not have."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known - {"name", "importance"})
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: not a key of model=sir; its keys are {', '.join(sorted(known))}")
        return cls(**{k: v for k, v in options.items() if k in known})
