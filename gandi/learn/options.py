"""The learners' settings as plain dataclasses, each checked as it is built: the nets' shapes,
the optimiser, the ratio fit, the CVAE's and sir's own keys. Torch-free, so that the config
schema built from them (``gandi.config.schema``) and ``--help`` load without torch."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, TypeVar, cast

from gandi.core.declare import SAMPLER_FINGERPRINTS, Added, Range, above, at_least, check, declared, metadata
from gandi.core.errors import ConfigError

UNIT = Range(0.0, high=1.0, high_open=True)  # [0, 1)


# the nets' fixed choices by name (gandi.learn.nets builds each; a test keeps the lists equal).
ACTIVATIONS = ("relu", "leaky_relu", "tanh")  # nets.ACTIVATION_MODULES
INITS = ("torch", "glorot")
# arch.kind's choices, read by the config check without torch: the kinds of nets.CONTEXT_ENCODERS,
# an open registry. An encoder registered there adds its kind here (gandi.core.tables.MirroredTable);
# one written into nets.py is named here too, for the command line, which checks before torch loads.
CONTEXT_KINDS: list[str] = ["dense", "conv"]


def check_arch_choices(init: str, **activations: str) -> None:
    """A ConfigError naming the first of ``arch.<activation key>`` and ``arch.init`` that is
    not one of its choices."""
    for key, value, choices in (*((k, v, ACTIVATIONS) for k, v in activations.items()), ("init", init, INITS)):
        if value not in choices:
            raise ConfigError(f"arch.{key}: must be one of {list(choices)} (got {value!r})")


@dataclass(frozen=True)
class NetSpec:
    """Everything needed to rebuild a net from a checkpoint (plain types only)."""

    kind: str  # one of CONTEXT_KINDS: a key of gandi.learn.nets.CONTEXT_ENCODERS
    in_dim: int  # size of x: action dim for D and w, noise dim for G
    out_dim: int
    context_shape: tuple[int, ...]
    hidden: tuple[int, ...]
    activation: str = "relu"
    conv_filters: int = 256
    init: str = "torch"  # only used when a net is built fresh; a checkpoint's weights replace it

    def __post_init__(self) -> None:
        check_arch_choices(self.init, activation=self.activation)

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
class ArchSettings:
    """The three nets' shapes for one domain, from the ``arch`` config group."""

    kind: str
    noise_dim: int = field(metadata=metadata(range=at_least(1)))
    d_hidden: tuple[int, ...] = field(metadata=metadata(range=at_least(1)))  # each layer's width
    g_hidden: tuple[int, ...] = field(metadata=metadata(range=at_least(1)))
    w_hidden: tuple[int, ...] = field(metadata=metadata(range=at_least(1)))
    activation: str = "relu"
    d_activation: str = "relu"
    conv_filters: int = declared(256, range=at_least(1))
    init: str = "torch"

    def __post_init__(self) -> None:
        check(self, "arch")
        check_arch_choices(self.init, activation=self.activation, d_activation=self.d_activation)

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
class OptimSettings:
    """One optimiser preset (the ``optim`` config group)."""

    name: str
    d_lr: float = field(metadata=metadata(range=above(0)))
    g_lr: float = field(metadata=metadata(range=above(0)))
    betas: tuple[float, float] = field(metadata=metadata(range=UNIT))
    ema_decay: float | None = field(metadata=metadata(range=UNIT))  # None: no EMA

    def __post_init__(self) -> None:
        check(self, "optim")


@dataclass(frozen=True)
class RatioSettings:
    """Settings of the importance-ratio fit (``model.importance`` in the config)."""

    lr: float = declared(1.0, range=above(0))
    max_epochs: int = declared(5000, range=at_least(1))
    batches_per_epoch: int = declared(1, range=at_least(1))  # 1 = full batch
    val_fraction: float = declared(0.2, range=Range(0.0, True, 1.0, True))
    patience: int = declared(200, range=at_least(1))
    # RuLSIF's relative ratio p / (alpha p + (1 - alpha) q); 0: the paper's p/q
    alpha: float = declared(0.0, range=UNIT)
    # cap w_hat at this quantile of its values on the pool; None: no cap
    clip_quantile: float | None = declared(None, range=Range(0.0, low_open=True, high=1.0))
    # warn when w_hat's effective sample size is below this share of the pool
    min_ess_share: float = declared(0.05, range=Range(0.0, high=1.0))
    context: str = "all"  # what w_hat conditions on: the sampler's context ("all") or the episode's omega only
    # None: the joint ratio, as the paper's; "node": w_hat divided by its mean over the actions
    # sampled at the same node (rows of one context), the conditional ratio p(a|s)/q(a|s) up to scale
    normalise: str | None = None
    # with normalise="node": a node's weights keep mean min(m, node_cap) instead of 1, m their
    # mean before normalising, so the joint ratio's state factor is bounded, not removed
    node_cap: float | None = declared(None, range=above(0))

    def __post_init__(self) -> None:
        check(self, "model.importance")
        if self.normalise not in (None, "node"):
            raise ConfigError(f"model.importance.normalise: must be null or 'node' (got {self.normalise!r})")
        if self.node_cap is not None and self.normalise != "node":
            raise ConfigError(
                "model.importance.node_cap: bounds the state factor that normalise=node removes, "
                f"so it needs model.importance.normalise=node (got normalise={self.normalise!r})"
            )
        if self.context not in ("all", "omega"):
            raise ConfigError(f"model.importance.context: must be 'all' or 'omega' (got {self.context!r})")


_Options = TypeVar("_Options", bound="ModelOptions")


class ModelOptions:
    """A model's own settings: the model group's keys besides ``name`` and ``importance``
    (the ratio's, ``RatioSettings``), parsed once into the subclass for ``model=<MODEL>``."""

    MODEL: ClassVar[str]

    @property
    def needs_draws(self) -> bool:
        """Whether the model learns from every draw of the searches (``gandi.plan.experience.Draws``),
        not only from the tree's edges."""
        return False

    @classmethod
    def from_options(cls: type[_Options], options: Mapping[str, Any]) -> _Options:
        """From the model group's values, refusing keys the settings do not have."""
        known = {f.name for f in fields(cast(Any, cls))}
        unknown = sorted(set(options) - known - {"name", "importance"})
        if unknown:
            model = options.get("name", cls.MODEL)
            raise ConfigError(
                f"model.{unknown[0]}: not a key of model={model}; its keys are {', '.join(sorted(known))}"
            )
        return cast(Any, cls)(**{k: v for k, v in options.items() if k in known})


def check_flags(options: object, *keys: str) -> None:
    """A ConfigError naming the first of ``keys`` of ``options`` that is not a bool."""
    for key in keys:
        if not isinstance(getattr(options, key), bool):
            raise ConfigError(f"model.{key}: must be true or false (got {getattr(options, key)!r})")


@dataclass(frozen=True)
class Feasibility(ModelOptions):
    """The feasibility classifier's keys, which every model that plans with it shares
    (conf/model/keys/feasibility.yaml): with ``feasibility``, its candidates are weighed by
    P_hat(feasible) ** ``feasibility_power``, P_hat fit on every draw of the experience's searches
    (``gandi.learn.classifiers.feasibility``)."""

    feasibility: bool = declared(False, added=Added("2026-12-22", False, SAMPLER_FINGERPRINTS))
    feasibility_power: float = declared(1.0, added=Added("2026-12-22", 1.0, SAMPLER_FINGERPRINTS), range=at_least(0))

    @property
    def needs_draws(self) -> bool:
        return self.feasibility


@dataclass(frozen=True)
class GeneratorSettings(Feasibility):
    """The planning-time keys of the models that plan with a trained generator (the GANs, the
    CVAE): with ``feasibility``, each action returned is one of ``feasibility_candidates``
    generated ones, drawn by their weight (``gandi.learn.generators.weighted_draws``)."""

    MODEL: ClassVar[str] = "gan"

    feasibility_candidates: int = declared(8, added=Added("2026-12-22", 8, SAMPLER_FINGERPRINTS), range=at_least(1))

    def __post_init__(self) -> None:
        check(self, "model")
        check_flags(self, "feasibility")


FAMILIES = ("gan", "replay", "flow")
FAMILY_ADDED = "2026-12-24"


@dataclass(frozen=True)
class FamilySettings(GeneratorSettings):
    """The keys of the models whose generator is one of several families (``model.family``):
    the paper's GAN; ``replay``, the target set itself drawn at a context's nearest rows with
    Gaussian jitter (``gandi.learn.generators.replay``), nothing trained; ``flow``, a conditional
    normalizing flow fit by (w_hat-)weighted maximum likelihood (``gandi.learn.generators.flow``)."""

    MODEL: ClassVar[str] = "gandi"

    family: str = declared("gan", added=Added(FAMILY_ADDED, "gan", SAMPLER_FINGERPRINTS), choices=FAMILIES)
    # replay: the std of the Gaussian jitter, in the normalised action space [-1, 1]
    replay_jitter: float = declared(0.05, added=Added(FAMILY_ADDED, 0.05, SAMPLER_FINGERPRINTS), range=at_least(0))
    # replay: a context draws from its this many nearest target rows (and every row tied with the last)
    replay_neighbours: int = declared(30, added=Added(FAMILY_ADDED, 30, SAMPLER_FINGERPRINTS), range=at_least(1))
    # flow: the number of coupling transforms, and each one's conditioner widths
    flow_transforms: int = declared(3, added=Added(FAMILY_ADDED, 3, SAMPLER_FINGERPRINTS), range=at_least(1))
    flow_hidden: tuple[int, ...] = declared(
        (64, 64), added=Added(FAMILY_ADDED, [64, 64], SAMPLER_FINGERPRINTS), range=at_least(1)
    )
    # flow: the held-out share of the target rows whose weighted likelihood is logged and may select the epoch
    flow_val_fraction: float = declared(
        0.2, added=Added(FAMILY_ADDED, 0.2, SAMPLER_FINGERPRINTS), range=Range(0.0, True, 1.0, True)
    )

    # flow: stop after this many epochs without a better held-out likelihood; None: train the whole budget
    flow_patience: int | None = declared(50, added=Added(FAMILY_ADDED, 50, SAMPLER_FINGERPRINTS), range=at_least(1))

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "flow_hidden", tuple(self.flow_hidden))  # a YAML list


def family_of(options: ModelOptions | None) -> str | None:
    """``model.family`` of the options that have one (``FamilySettings``), else None."""
    return options.family if isinstance(options, FamilySettings) else None


@dataclass(frozen=True)
class CVAESettings(GeneratorSettings):
    """The CVAE's own settings (``model.*`` of conf/model/cvae.yaml)."""

    MODEL: ClassVar[str] = "cvae"

    beta: float = declared(1.0, range=above(0))  # weight of the KL term
    # Fixed std of the Gaussian decoder, in the normalised action space. Since only the decoder's
    # mean is sampled, this is the spread the model may leave unexplained by z: it must be well
    # below the data's own spread (in a linear CVAE the sampled variance is var - decoder_std^2,
    # and zero once decoder_std^2 >= var: "MSE + KL", decoder_std^2 = 0.5, collapses the toy's modes).
    decoder_std: float = declared(0.05, range=above(0))


SELECT_MODES = ("sample", "top")
DOMAIN_CONTEXTS = ("state", "omega")


@dataclass(frozen=True)
class SIRSettings(Feasibility):
    """The planning-time keys of ``model=sir`` (the ratio's own are ``model.importance``)."""

    MODEL: ClassVar[str] = "sir"

    candidates: int = declared(8, range=at_least(1))  # M: uninformed candidates per returned action
    # tau: draw proportional to w_hat ** (1 / tau); lower is greedier
    temperature: float = declared(1.0, range=above(0))
    # sample: k drawn without replacement by weight; top: the k highest
    select: str = declared("sample", choices=SELECT_MODES)
    # where the candidates come from: None, the domain's uninformed sampler; a trained generator's
    # epoch_XXX.pt (same domain and context), that generator
    generator: str | None = None
    domain_context: str = declared(
        "state", choices=DOMAIN_CONTEXTS
    )  # the domain.context it asks for (bin packing, stow)
    staged: bool = True  # with a StagedSampler: score first-stage candidates, complete the chosen only
    # a node's next expansions whose candidates one net call draws and scores; None: as many as the
    # search has expanded a node on average so far, at most AUTO_EXPANSIONS_CAP
    expansions_per_call: int | None = declared(None, range=at_least(1))
    # set the temperature at fit time so that the ratio's mean effective share of a node's
    # candidates is this (gandi.learn.ratio.sharpness); None: use ``temperature``
    target_ess: float | None = declared(None, range=Range(0.0, low_open=True, high=1.0))
    # with feasibility (Feasibility's keys), candidates are scored by w_hat * P_hat(feasible) ** feasibility_power
    # score the whole action, its discrete choice included (gandi.plan.views), not the continuous columns only
    score_choice: bool = declared(False, added=Added("2026-12-22", False, SAMPLER_FINGERPRINTS))

    def __post_init__(self) -> None:
        check(self, "model")
        check_flags(self, "staged", "feasibility", "score_choice")
        if self.generator is not None and not Path(self.generator).is_file():
            raise ConfigError(f"model.generator: no such checkpoint file (got {self.generator!r})")


@dataclass(frozen=True)
class FeasibilitySettings:
    """The fit of the feasibility classifier (``gandi.learn.classifiers.feasibility``): Adam on mini-batches
    of the draws, early-stopped on the log loss of held-out episodes' draws. An epoch is a fixed
    number of batches, so that the fit takes as many steps on 3,000 draws as on 15,000. Not
    config keys."""

    lr: float = 1e-3
    batches_per_epoch: int = 16
    max_batch_size: int = 1024
    max_epochs: int = 200
    patience: int = 15
    val_fraction: float = 0.2  # held-out share of the episodes
