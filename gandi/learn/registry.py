"""The model registry: every sampler the framework trains, evaluates and reports, in one table.

An entry says what the sampler trains on (a ``gandi.learn.training_data`` builder, or None for an
untrained sampler), how it becomes a sampler from that (``fit``, a ``FitStrategy``; default:
train the GAN), how a trained one is loaded from a checkpoint for planning, and how the report
draws it. Training (``gandi.learn.fitting``) and evaluation (``gandi.evaluate.trials``) read this
table. What the torch-free code reads of each entry (its name, colour, flags, options and family
names: ``ModelSpec.about``) is ``gandi.learn.models.MODELS``, where the built-in entries are
written and which this table keeps in step: an entry set here at run time is there too. A new
sampler is an entry there, its torch-backed parts here, and a ``conf/model/`` file.

``TrainModuleFit`` trains a ``gandi.learn.training.trainer.TrainModule`` on the builder's tensors (rows of
(action, context[, weight])): one with ``sample(context, noise)`` for the training figures, a
``sampling_generator`` (the net (noise, context) -> action that plans after training) and
``export_weights()`` holding that net as ``generator``, which is what
``GeneratorSampler.from_checkpoint`` loads. ``RatioFit`` (``sir``) has no generator: it writes
one ``checkpoint`` instead, and with no epochs, evaluation plans with that checkpoint and
selects none.

An entry's ``families`` are the other generators of its targets (``model.family``: ``replay``,
``flow``); ``model_spec(name, options)`` returns the entry as the options' family changes it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from gandi.core.rng import Streams
from gandi.core.tables import MirroredTable
from gandi.learn.generators.cvae import cvae_module
from gandi.learn.generators.flow import FlowSampler, flow_module, flow_sampler
from gandi.learn.generators.gan import GANModule
from gandi.learn.generators.generator import GeneratorSampler, buffered_planning_sampler
from gandi.learn.generators.replay import ReplayFit, ReplaySampler
from gandi.learn.generators.weighted_draws import weighted_generator
from gandi.learn.generators.weighted_gan import weighted_gan_module, weighted_pool
from gandi.learn.models import DEFAULT_FAMILY, Model, model_of
from gandi.learn.models import MODELS as ABOUT
from gandi.learn.options import FamilySettings, ModelOptions, family_of
from gandi.learn.ratio.ratio_fit import RatioFit
from gandi.learn.ratio.resampling import RatioScorer, resampling_planning_sampler, scored_view
from gandi.learn.settings import LearnSettings
from gandi.learn.training.module_fit import TrainModuleFit
from gandi.learn.training_data import TargetBuilder, bootstrap, on_target, pool, ratio_only
from gandi.learn.training_job import FitStrategy
from gandi.plan.search import Sampler
from gandi.plan.views import ActionView, learned_view


def gan_module(settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> GANModule:
    """The paper's GAN: D and G of the configured architecture, noise from its own stream."""
    arch = settings.arch
    return GANModule(
        arch.discriminator(action_dim, context_shape),
        arch.generator(action_dim, context_shape),
        settings.optim,
        noise_seed=Streams(settings.train.seed).gan_noise_seed(),
    )


class SamplerSetup(Protocol):
    """What turning a loaded checkpoint into a planning sampler may use (``gandi.evaluate.trials.TrialSetup``)."""

    @property
    def sampler_buffer(self) -> int: ...
    @property
    def sampler_lookahead(self) -> int: ...
    @property
    def uniform_mix(self) -> float: ...
    @property
    def model_options(self) -> Any: ...


def generator_planning_sampler(domain: Any, generator: GeneratorSampler, setup: SamplerSetup) -> Sampler:
    """A trained generator, weighed by its feasibility model where ``model.feasibility`` asks
    (``gandi.learn.generators.weighted_draws``), buffered per context
    (``gandi.learn.generators.generator.buffered_planning_sampler``)."""
    return buffered_planning_sampler(
        domain,
        weighted_generator(generator, setup.model_options),
        setup.sampler_buffer,
        setup.sampler_lookahead,
        setup.uniform_mix,
    )


def sir_planning_sampler(domain: Any, scorer: RatioScorer, setup: SamplerSetup) -> Sampler:
    """The domain's uninformed sampler resampled by the ratio (``gandi.learn.ratio.resampling``)."""
    return resampling_planning_sampler(
        domain, scorer, setup.model_options, setup.uniform_mix, setup.sampler_lookahead, setup.sampler_buffer
    )


@dataclass(frozen=True)
class Family:
    """What ``model.family=<name>`` changes of a model's entry: how its targets become its
    sampler and how that is loaded; its targets too, where the family learns from others."""

    fit: FitStrategy
    load_sampler: Callable[[str, str], Any]
    targets: TargetBuilder | None = None  # None: the model's own


REPLAY = Family(ReplayFit(), ReplaySampler.from_checkpoint)
FLOW_FIT = TrainModuleFit(
    flow_module,
    held_out=lambda settings: (
        settings.options_as(FamilySettings).flow_val_fraction,
        settings.options_as(FamilySettings).flow_patience,
    ),
    as_sampler=flow_sampler,
)
# the flow learns the targets' density: from the on-target rows for gan, and for gandi from the
# pool weighted by w_hat, the bootstrap's expectation without its resampling noise
FLOW = Family(FLOW_FIT, FlowSampler.from_checkpoint)
WEIGHTED_FLOW = Family(FLOW_FIT, FlowSampler.from_checkpoint, weighted_pool)


@dataclass(frozen=True)
class ModelSpec:
    name: str
    targets: TargetBuilder | None  # what its GAN trains on; None: not trained (the uniform sampler)
    colour: str  # in the report's curves
    in_sample_figure: bool = False  # drawn in the report's samples.png
    # (checkpoint path, device) -> what plan_with turns into the sampler a trial plans with
    load_sampler: Callable[[str, str], Any] = GeneratorSampler.from_checkpoint
    plan_with: Callable[[Any, Any, SamplerSetup], Sampler] = generator_planning_sampler
    fit: FitStrategy = TrainModuleFit(gan_module)  # how its targets become its sampler
    # parses the model group's own keys into its settings (``LearnSettings.options``), raising ConfigError on a bad one
    options: Callable[[Mapping[str, Any]], Any] | None = None
    # (domain, model options) -> what it learns of an action (default: the continuous columns)
    view: Callable[[Any, Any], ActionView] = lambda domain, options: learned_view(domain)
    # model.family -> its entry's changes; the default family, gan, is the entry itself
    families: Mapping[str, Family] = field(default_factory=dict)
    # it plans with a staged base search, which a learned domain.base_proposal orders (sir's)
    stages_bases: bool = False

    @classmethod
    def of(cls, model: Model, targets: TargetBuilder | None, **parts: Any) -> ModelSpec:
        """``model`` (``gandi.learn.models``) with its torch-backed ``parts``: a ValueError
        where they disagree with it (trained or not, its family names)."""
        spec = cls(
            model.name,
            targets,
            model.colour,
            model.in_sample_figure,
            options=model.options,
            stages_bases=model.stages_bases,
            **parts,
        )
        if spec.about != model:
            raise ValueError(f"the registry's parts of model {model.name!r} make {spec.about}, not {model}")
        return spec

    @property
    def about(self) -> Model:
        """What the torch-free code reads of the entry (``gandi.learn.models.MODELS``)."""
        return Model(
            self.name,
            self.colour,
            self.trained,
            self.in_sample_figure,
            self.options,
            tuple(self.families),
            self.stages_bases,
        )

    def of_family(self, family: str) -> ModelSpec:
        """The entry as ``model.family=<family>`` trains and plans with it."""
        self.about.check_family(family)
        if family == DEFAULT_FAMILY:
            return self
        chosen = self.families[family]
        return dataclasses.replace(
            self,
            fit=chosen.fit,
            load_sampler=chosen.load_sampler,
            targets=chosen.targets or self.targets,
            families={},
        )

    @property
    def checkpoint(self) -> str | None:
        """A model without epochs: the file under checkpoints/ it plans with."""
        return self.fit.checkpoint

    @property
    def selects_epoch(self) -> bool:
        """Whether evaluation picks one of its epochs' checkpoints (the paper's selection)."""
        return self.checkpoint is None

    @property
    def held_out_likelihood(self) -> bool:
        """Whether its training logs a held-out likelihood every epoch (``eval.select_by=nll``)."""
        return isinstance(self.fit, TrainModuleFit) and self.fit.held_out is not None

    @property
    def trained(self) -> bool:
        return self.targets is not None


GENERATOR_FAMILIES = {"replay": REPLAY, "flow": FLOW}


def _set_about(name: str, spec: ModelSpec) -> None:
    ABOUT[name] = spec.about


def _delete_about(name: str) -> None:
    ABOUT.pop(name, None)


def _spec(name: str, targets: TargetBuilder | None, **parts: Any) -> ModelSpec:
    """The entry of ``gandi.learn.models.MODELS[name]`` with its torch-backed parts."""
    return ModelSpec.of(ABOUT[name], targets, **parts)


# by name, in gandi.learn.models.MODELS's order (a test keeps the two tables' names equal)
MODELS: MirroredTable[ModelSpec] = MirroredTable(
    {
        spec.name: spec
        for spec in (
            _spec("uniform", None),
            _spec("gan", on_target, families=GENERATOR_FAMILIES),
            _spec("gan_unweighted", pool, families=GENERATOR_FAMILIES),
            _spec("gan_weighted", weighted_pool, fit=TrainModuleFit(weighted_gan_module)),
            _spec("gandi", bootstrap, families={"replay": REPLAY, "flow": WEIGHTED_FLOW}),
            _spec("cvae", on_target, fit=TrainModuleFit(cvae_module)),
            _spec(
                "sir",
                ratio_only,
                load_sampler=RatioScorer.from_checkpoint,
                plan_with=sir_planning_sampler,
                fit=RatioFit(),
                view=scored_view,
            ),
        )
    },
    on_set=_set_about,
    on_delete=_delete_about,
)


def model_spec(name: str, options: ModelOptions | None = None) -> ModelSpec:
    """The registry entry for ``model.name``, of the family ``options`` (the model's parsed
    settings) names where they have one; a ConfigError naming the key."""
    model_of(name)  # the ConfigError of an unknown name
    return MODELS[name].of_family(family_of(options) or DEFAULT_FAMILY)
