"""The config schema: typed dataclasses in Hydra's ConfigStore, with the YAML files as presets
over them, so that a wrong type or an unknown key is refused while Hydra composes, naming the
key. (Hydra lets ``+key=value`` add a key even to a typed node; ``gandi.config.validation.validate``
refuses those, by the schema, before anything is written.)

Most groups mirror a settings dataclass (``gandi.config.settings``, ``gandi.learn.settings``,
``gandi.learn.nets``, ``gandi.learn.generators.gan``, ``gandi.plan.search``, ``gandi.learn.ratio.importance``,
``gandi.learn.generators.cvae``), and their schemas are derived from it
(``schema_of``), so a field is declared once. A domain's spec declares its presets' own keys
(``gandi_tasks.spec``), exactly those its presets have, because they are part of the
experience and instance cache keys; a planned domain's schema adds the keys all of them have.

Each field also declares what it is for (its ``Role``) and, for a number, its ``Range``
(``gandi.core.declare``): ``gandi.config.identity`` derives a run's fingerprints and cache keys
from the roles, and ``gandi.config.inputs`` checks every number against its range before
anything is written.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Optional, Union, cast

from omegaconf import MISSING

from gandi.config.groups import CollectSettings, DiagnoseSettings, EvalSettings
from gandi.core.declare import SAMPLER_FINGERPRINTS, Added, Role, at_least, declared, metadata
from gandi.learn.options import ArchSettings, CVAESettings, FamilySettings, OptimSettings, RatioSettings, SIRSettings
from gandi.learn.settings import TrainSettings
from gandi.plan.search import Budget, PlannerSettings
from gandi_tasks.spec import domain_specs


def _schema_type(hint: Any) -> Any:
    """A settings annotation as a type OmegaConf validates: tuples as lists, ``X | None`` as Optional."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return Optional[_schema_type(inner[0])] if len(inner) == 1 else Any  # noqa: UP045 (a runtime type for OmegaConf)
    if origin in (tuple, list):
        return types.GenericAlias(list, (_schema_type(args[0]),)) if args else list[Any]
    if dataclasses.is_dataclass(hint):
        return schema_of(cast(type, hint))
    return hint


@functools.cache
def schema_of(settings: type, exclude: tuple[str, ...] = ()) -> type:
    """A mutable, OmegaConf-ready copy of the settings dataclass ``settings``: same fields,
    defaults (MISSING where it has none) and declarations (``gandi.core.declare``), without ``exclude``."""
    hints = typing.get_type_hints(settings)
    specs = []
    for f in dataclasses.fields(settings):
        if f.name in exclude:
            continue
        kind = _schema_type(hints[f.name])
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
            if dataclasses.is_dataclass(default):
                factory = functools.partial(kind, **dataclasses.asdict(cast(Any, default)))
                default = field(default_factory=factory, metadata=f.metadata)
            elif isinstance(default, tuple):
                default = field(default_factory=functools.partial(list, default), metadata=f.metadata)
            else:
                default = field(default=default, metadata=f.metadata)
        else:
            default = field(default=MISSING, metadata=f.metadata)
        specs.append((f.name, kind, default))
    schema = dataclasses.make_dataclass(f"{settings.__name__}Schema", specs)
    schema.__module__ = __name__  # named gandi.config.schema.<X>Schema in OmegaConf's messages
    return schema


@dataclass
class TrainSchema(schema_of(TrainSettings, exclude=("seed", "device"))):  # type: ignore[misc]
    """The train group: one seed's training (the run's seed and device are top-level), and
    ``seeds``, the seeds one job runs (``gandi.run.job.run``), which no single run has."""

    seeds: list[int] | None = declared(None, role=Role.SCHEDULE, range=at_least(0))


EvalSchema = schema_of(EvalSettings)
CollectSchema = schema_of(CollectSettings)
ArchSchema = schema_of(ArchSettings)
OptimSchema = schema_of(OptimSettings)
PlannerSchema = schema_of(PlannerSettings, exclude=("prefilter_draws",))  # set from model.prefilter
BudgetSchema = schema_of(Budget, exclude=("clock",))  # a domain's budget; the clock is the planner's
ImportanceSchema = schema_of(RatioSettings)


DiagnoseSchema = schema_of(DiagnoseSettings)  # python -m gandi.diagnose's keys


# ---- models: the name, plus the keys of the models that have them -------------------------


@dataclass
class ModelSchema:
    """The keys every model has: its name, and the planning-time prefilter (``gandi.plan.search.prefiltered``)."""

    name: str = MISSING
    # redraw the actions the domain's cheap checks refuse before the arm check, in selection and
    # evaluation (uniform's paired searches too), at most prefilter_draws per returned action
    prefilter: bool = declared(False, added=Added("2026-12-24", False, SAMPLER_FINGERPRINTS))
    prefilter_draws: int = declared(8, added=Added("2026-12-24", 8, SAMPLER_FINGERPRINTS), range=at_least(2))


@dataclass
class WeightedModelSchema(ModelSchema):
    """A model trained with the importance ratio w_hat (gandi, gan_weighted)."""

    importance: ImportanceSchema = field(default_factory=ImportanceSchema)  # type: ignore[valid-type]  # built by schema_of


def _model_schema(name: str, settings: type, base: type) -> type:
    """``base`` with the fields of the model's settings dataclass (their declarations too)."""
    specs = [
        (
            f.name,
            f.type,
            field(default_factory=f.default_factory, metadata=f.metadata)
            if f.default_factory is not dataclasses.MISSING
            else field(default=f.default, metadata=f.metadata),
        )
        for f in dataclasses.fields(schema_of(settings))
    ]
    return dataclasses.make_dataclass(name, specs, bases=(base,))


GeneratorModelSchema = _model_schema("GeneratorModelSchema", FamilySettings, ModelSchema)
WeightedGeneratorModelSchema = _model_schema("WeightedGeneratorModelSchema", FamilySettings, WeightedModelSchema)
SIRModelSchema = _model_schema("SIRModelSchema", SIRSettings, WeightedModelSchema)
CVAEModelSchema = _model_schema("CVAEModelSchema", CVAESettings, ModelSchema)


# ---- domains: the keys every planned domain has, and each preset's own (gandi_tasks.spec) ----


@dataclass
class PlanningDomainSchema:
    name: str = field(default=MISSING, metadata=metadata(Role.PROBLEM))
    context_shape: list[int] | None = field(default=MISSING, metadata=metadata(Role.PROBLEM))
    # not a search setting, but in the experience cache's key since its first caches
    train_epochs: int = field(default=MISSING, metadata=metadata(Role.SEARCH))
    budget: BudgetSchema = field(default_factory=BudgetSchema, metadata=metadata(Role.SEARCH))  # type: ignore[valid-type]  # built by schema_of


def _domain_schema(keys: type, planned: bool) -> type:
    """A preset's schema: its domain's own keys, after those every planned domain has (the toy's are all its own)."""
    name = keys.__name__.removesuffix("Keys") + "Schema"  # as OmegaConf's messages name it
    schema = dataclasses.make_dataclass(name, [], bases=(keys, PlanningDomainSchema) if planned else (keys,))
    schema.__module__ = __name__
    return schema


def domain_schemas() -> dict[str, type]:
    """conf/domain/ preset -> its schema, from every domain's spec."""
    return {
        preset: _domain_schema(keys, spec.planned)
        for spec in domain_specs().values()
        for preset, keys in spec.presets.items()
    }


# ---- the whole config ----------------------------------------------------------------------


@dataclass
class GandiConfig:
    """The primary config's schema; ``domain`` and ``model`` take the schema their preset names.

    A group's role is its keys' unless a key declares its own (the domain's and collect's keys
    each declare one)."""

    domain: Any = MISSING
    model: Any = field(default=MISSING, metadata=metadata(Role.SAMPLER))
    arch: ArchSchema = field(default_factory=ArchSchema, metadata=metadata(Role.SAMPLER))  # type: ignore[valid-type]  # built by schema_of
    optim: OptimSchema = field(default_factory=OptimSchema, metadata=metadata(Role.SAMPLER))  # type: ignore[valid-type]  # built by schema_of
    planner: PlannerSchema = field(default_factory=PlannerSchema, metadata=metadata(Role.PLANNER))  # type: ignore[valid-type]  # built by schema_of
    train: TrainSchema = field(default_factory=TrainSchema, metadata=metadata(Role.TRAINING))
    eval: EvalSchema = field(default_factory=EvalSchema, metadata=metadata(Role.EVALUATION))  # type: ignore[valid-type]  # built by schema_of
    collect: CollectSchema = field(default_factory=CollectSchema)  # type: ignore[valid-type]  # built by schema_of
    diagnose: DiagnoseSchema = field(default_factory=DiagnoseSchema, metadata=metadata(Role.BOOKKEEPING))  # type: ignore[valid-type]  # built by schema_of
    seed: int = declared(0, role=Role.SAMPLER, range=at_least(0))
    device: str = declared("cpu", role=Role.EVALUATION)
    threads: int = declared(1, role=Role.BOOKKEEPING, range=at_least(1))
    overwrite: bool = declared(False, role=Role.BOOKKEEPING)
    rule_commit: str | None = declared(None, role=Role.BOOKKEEPING)  # the commit of the rule a run is under
    stage: str = declared("all", role=Role.EVALUATION, choices=("all", "collect", "train"))


# Schemas the domain and model presets name in their defaults lists, e.g.
# ``- /schema/domain@_here_: stow`` then ``- _self_`` (kept out of the groups users pick from).
PRESET_SCHEMAS: dict[str, dict[str, type]] = {
    "domain": domain_schemas(),
    "model": {
        "plain": ModelSchema,
        "generator": GeneratorModelSchema,
        "weighted": WeightedGeneratorModelSchema,
        "cvae": CVAEModelSchema,
        "sir": SIRModelSchema,
    },
}


def register_schema() -> None:
    """Put the schema in Hydra's ConfigStore. The entry points do it on import; code that
    composes the config itself (Hydra's compose API) calls it first. Not done by ``import gandi``,
    which stays free of Hydra for library use (so Hydra is imported here, not with the schema)."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    store.store(name="gandi_schema", node=GandiConfig)
    for group, schemas in PRESET_SCHEMAS.items():
        for name, node in schemas.items():
            store.store(group=f"schema/{group}", name=name, node=node)
