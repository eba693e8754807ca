"""The config schema: typed dataclasses in Hydra's ConfigStore, with the YAML files as presets
over them, so that a wrong type or an unknown key is refused while Hydra composes, naming the
key. (Hydra lets ``+key=value`` add a key even to a typed node; ``gandi.config.validation.validate``
refuses those, by the schema, before anything is written.)

Most groups mirror a settings dataclass (``gandi.config.settings``, ``gandi.learn.settings``,
``gandi.learn.nets``, ``gandi.learn.gan``, ``gandi.plan.search``, ``gandi.learn.importance``,
``gandi.learn.cvae``), and their schemas are derived from it
(``schema_of``), so a field is declared once. The domains have no settings class (their
tasks read plain mappings), so their schemas are written here; each declares exactly the keys
its presets have, because the domain's keys are part of the experience and instance cache keys.

Types only: ranges (k >= 1, budgets > 0, ...) are checked by ``gandi.config.validation.validate`` before
anything is written.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Optional, Union, cast

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from gandi.config.settings import CollectSettings, EvalSettings
from gandi.learn.options import ArchConfig, CVAESettings, GanOptim, RatioTraining, SIRSettings
from gandi.learn.settings import TrainSettings
from gandi.plan.search import Budget, PlannerSettings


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
    """A mutable, OmegaConf-ready copy of the settings dataclass ``settings``: same fields and
    defaults (MISSING where it has none), without ``exclude``."""
    hints = typing.get_type_hints(settings)
    specs = []
    for f in dataclasses.fields(settings):
        if f.name in exclude:
            continue
        kind = _schema_type(hints[f.name])
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
            if dataclasses.is_dataclass(default):
                default = field(default_factory=functools.partial(kind, **dataclasses.asdict(cast(Any, default))))
            elif isinstance(default, tuple):
                default = field(default_factory=functools.partial(list, default))
            else:
                default = field(default=default)
        else:
            default = field(default=MISSING)
        specs.append((f.name, kind, default))
    schema = dataclasses.make_dataclass(f"{settings.__name__}Schema", specs)
    schema.__module__ = __name__  # named gandi.config.schema.<X>Schema in OmegaConf's messages
    return schema


@dataclass
class TrainSchema(schema_of(TrainSettings, exclude=("seed", "device"))):  # type: ignore[misc]
    """The train group: one seed's training (the run's seed and device are top-level), and
    ``seeds``, the seeds one job runs (``gandi.run.job.run``), which no single run has."""

    seeds: list[int] | None = None


EvalSchema = schema_of(EvalSettings)
CollectSchema = schema_of(CollectSettings)
ArchSchema = schema_of(ArchConfig)
OptimSchema = schema_of(GanOptim)
PlannerSchema = schema_of(PlannerSettings)
BudgetSchema = schema_of(Budget)
ImportanceSchema = schema_of(RatioTraining)


@dataclass
class DiagnoseSchema:
    """``python -m gandi.diagnose``'s keys (conf/config.yaml documents each)."""

    instances: int = 20
    seed_start: int = MISSING
    budgets: list[int] | None = None
    draws_per_state: int = 30
    classify_per_state: int = 8
    max_depth: int = 10
    solver_samples: int = 1000
    checkpoint: str | None = None


# ---- models: the name, plus the keys of the models that have them -------------------------


@dataclass
class ModelSchema:
    name: str = MISSING


@dataclass
class WeightedModelSchema(ModelSchema):
    """A model trained with the importance ratio w_hat (gandi, gan_weighted)."""

    importance: ImportanceSchema = field(default_factory=ImportanceSchema)  # type: ignore[valid-type]  # built by schema_of


SIRModelSchema = dataclasses.make_dataclass(
    "SIRModelSchema",
    [(f.name, f.type, field(default=f.default)) for f in dataclasses.fields(schema_of(SIRSettings))],
    bases=(WeightedModelSchema,),
)

CVAEModelSchema = dataclasses.make_dataclass(
    "CVAEModelSchema",
    [(f.name, f.type, field(default=f.default)) for f in dataclasses.fields(schema_of(CVAESettings))],
    bases=(ModelSchema,),
)


# ---- domains -------------------------------------------------------------------------------


@dataclass
class PlanningDomainSchema:
    name: str = MISSING
    context_shape: list[int] | None = MISSING
    train_epochs: int = MISSING
    budget: BudgetSchema = field(default_factory=BudgetSchema)  # type: ignore[valid-type]  # built by schema_of


@dataclass
class BinPackingWideSchema(PlanningDomainSchema):
    """The paper's 1 m layout, calibrated before the backtracking search existed (no penalty key)."""

    width: float = MISSING
    depth: float = MISSING
    n_obj_choices: list[int] = MISSING
    size_min: list[float] = MISSING
    size_max: list[float] = MISSING
    context: str = "omega"
    context_shapes: dict[str, list[int]] = MISSING
    ik: str = "analytic"  # how the arm checks solve IK: analytic (panda_py's closed form) or pybullet


@dataclass
class BinPackingSchema(BinPackingWideSchema):
    reconsider_penalty: float = MISSING


@dataclass
class StowSchema(PlanningDomainSchema):
    context: str = "omega"
    n_obstacles: int = MISSING
    obstacle_size: float = MISSING
    n_objects: int = MISSING
    object_size: float = MISSING
    context_shapes: dict[str, list[Any]] = MISSING  # entries interpolate n_obstacles and n_objects
    uniform_placements: str = MISSING
    reconsider_penalty: float = MISSING
    ik: str = "analytic"


@dataclass
class ReconfigurationSchema(PlanningDomainSchema):
    min_blockers: int = MISSING
    sampler_buffer: int = MISSING
    sampler_lookahead: int = MISSING
    ik: str = "analytic"


@dataclass
class MixtureSchema:
    means: list[list[float]] = MISSING
    stds: list[float] | None = None
    covs: list[Any] | None = None  # full covariance matrices, one per component
    weights: list[float] = MISSING


@dataclass
class ToyGMMSchema:
    name: str = "toy_gmm"
    n_p: int = MISSING
    n_q: int = MISSING
    p: MixtureSchema = MISSING
    q: MixtureSchema = MISSING
    action_low: list[float] = MISSING
    action_high: list[float] = MISSING
    context_shape: list[int] = MISSING


# ---- the whole config ----------------------------------------------------------------------


@dataclass
class GandiConfig:
    """The primary config's schema; ``domain`` and ``model`` take the schema their preset names."""

    domain: Any = MISSING
    model: Any = MISSING
    arch: ArchSchema = field(default_factory=ArchSchema)  # type: ignore[valid-type]  # built by schema_of
    optim: OptimSchema = field(default_factory=OptimSchema)  # type: ignore[valid-type]  # built by schema_of
    planner: PlannerSchema = field(default_factory=PlannerSchema)  # type: ignore[valid-type]  # built by schema_of
    train: TrainSchema = field(default_factory=TrainSchema)
    eval: EvalSchema = field(default_factory=EvalSchema)  # type: ignore[valid-type]  # built by schema_of
    collect: CollectSchema = field(default_factory=CollectSchema)  # type: ignore[valid-type]  # built by schema_of
    diagnose: DiagnoseSchema = field(default_factory=DiagnoseSchema)
    seed: int = 0
    device: str = "cpu"
    threads: int = 1
    overwrite: bool = False
    stage: str = "all"


# Schemas the domain and model presets name in their defaults lists, e.g.
# ``- /schema/domain@_here_: stow`` then ``- _self_`` (kept out of the groups users pick from).
PRESET_SCHEMAS: dict[str, dict[str, type]] = {
    "domain": {
        "bin_packing": BinPackingSchema,
        "bin_packing_wide": BinPackingWideSchema,
        "stow": StowSchema,
        "reconfiguration": ReconfigurationSchema,
        "toy_gmm": ToyGMMSchema,
    },
    "model": {"plain": ModelSchema, "weighted": WeightedModelSchema, "cvae": CVAEModelSchema, "sir": SIRModelSchema},
}


def register_schema() -> None:
    """Put the schema in Hydra's ConfigStore. The entry points do it on import; code that
    composes the config itself (Hydra's compose API) calls it first. Not done by ``import gandi``,
    which stays free of Hydra for library use."""
    store = ConfigStore.instance()
    store.store(name="gandi_schema", node=GandiConfig)
    for group, schemas in PRESET_SCHEMAS.items():
        for name, node in schemas.items():
            store.store(group=f"schema/{group}", name=name, node=node)
