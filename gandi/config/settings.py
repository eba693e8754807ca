"""A run's settings as plain dataclasses: the one boundary between Hydra and the rest.

The entry points (``gandi.main``, ``gandi.diagnose``) turn the composed config into a
``RunSettings`` once (``RunSettings.from_config``, after ``gandi.config.validation.validate``); training,
collection, selection, evaluation and the toy take these, so each can be called with no Hydra
in the call chain (build the dataclasses by hand). Each dataclass mirrors one config group,
ready to back a structured config.
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import DictConfig, OmegaConf

from gandi.config.groups import CollectSettings, EvalSettings
from gandi.config.identity import training_fingerprint
from gandi.core.errors import ConfigError
from gandi.learn.models import model_of
from gandi.learn.options import ArchSettings, OptimSettings, RatioSettings
from gandi.learn.settings import LearnSettings, TrainSettings
from gandi.plan.domains import is_planned
from gandi.plan.search import PlannerSettings


@dataclass(frozen=True)
class RunSettings:
    """One run of ``gandi.main`` (or ``gandi.diagnose``)."""

    # the domain group as plain values: its spec's keys typed it while Hydra composed, its builder
    # reads it (gandi.plan.domains), and the identities and the workers' domain caches take it as is
    domain: Mapping[str, Any]
    planner: PlannerSettings | None  # None for a domain that is not planned (the toy)
    learn: LearnSettings
    eval: EvalSettings = EvalSettings()
    collect: CollectSettings = CollectSettings()
    seed: int = 0
    device: str = "cpu"
    stage: str = "all"  # all | collect | train (collect and train, no selection or evaluation)
    threads: int = 1  # torch's intra-op threads
    overwrite: bool = False  # replace a finished run in the run folder
    rule_commit: str | None = None  # the commit of the rule the run is under (gandi.run.provenance)
    # model.prefilter: draws per returned action under which selection and evaluation redraw the
    # domain's cheap refusals; None: the paper's planner
    prefilter_draws: int | None = None
    # the whole config, resolved, as plain values: what the run folder records and its identities
    # (gandi.config.identity) are derived from
    resolved: Mapping[str, Any] = field(default_factory=dict)

    @property
    def domain_name(self) -> str:
        return str(self.domain["name"])

    @property
    def model(self) -> str:
        return self.learn.model

    @property
    def episodes(self) -> int | None:
        return self.learn.train.episodes

    @property
    def planner_config(self) -> Mapping[str, Any]:
        """The planner group as configured: part of the experience cache's key."""
        return self.resolved.get("planner", {})

    @property
    def planned(self) -> PlannerSettings:
        """The planner of a planning domain's run (``planner`` is None for the toy)."""
        if self.planner is None:
            raise ConfigError(f"domain.name: {self.domain_name!r} is not planned, so the run has no planner")
        return self.planner

    @classmethod
    def from_config(cls, cfg: DictConfig) -> RunSettings:
        """The composed config as settings (its values checked by gandi.config.validation.validate first)."""
        resolved = _plain(cfg)
        planned = is_planned(cfg.domain.name)
        return cls(
            domain=resolved["domain"],
            planner=PlannerSettings.from_config(resolved["planner"]) if planned else None,
            learn=learn_settings(cfg),
            eval=_group(EvalSettings, "eval", cfg.eval),
            collect=_group(CollectSettings, "collect", cfg.collect),
            seed=int(cfg.seed),
            device=str(cfg.device),
            stage=str(cfg.stage),
            threads=int(cfg.threads),
            overwrite=bool(cfg.overwrite),
            rule_commit=None if cfg.rule_commit is None else str(cfg.rule_commit),
            prefilter_draws=prefilter_draws(cfg.model),
            resolved=resolved,
        )


def _plain(node: Any) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]


def _group(cls: type, key: str, node: Any, handled: frozenset[str] = frozenset(), **given: Any) -> Any:
    """``cls`` from the config group ``key`` (its lists as tuples where the field is a tuple) and
    the values ``given`` from outside the group, refusing keys ``cls`` does not have except the
    ``handled`` ones, which the caller reads itself."""
    values = {k: v for k, v in _plain(node).items() if k not in handled}
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(
            f"{key}.{unknown[0]}: not a key of {key}; its keys are {', '.join(sorted(known - set(given)))}"
        )
    tuples = _tuple_fields(cls)
    return cls(**{k: tuple(v) if k in tuples and isinstance(v, list) else v for k, v in values.items()}, **given)


@functools.cache
def _tuple_fields(cls: type) -> frozenset[str]:
    hints = typing.get_type_hints(cls)
    return frozenset(f.name for f in fields(cls) if typing.get_origin(hints[f.name]) is tuple)


PREFILTER_KEYS = ("prefilter", "prefilter_draws")  # every model's (gandi.config.schema.ModelSchema), the planner's


def prefilter_draws(model: DictConfig) -> int | None:
    """``model.prefilter_draws`` where ``model.prefilter`` is on, else None (the schema types both)."""
    return int(model.prefilter_draws) if OmegaConf.select(model, "prefilter", default=False) else None


def learn_settings(cfg: DictConfig) -> LearnSettings:
    importance = OmegaConf.select(cfg, "model.importance")
    own = {k: v for k, v in _plain(cfg.model).items() if k not in ("name", "importance", *PREFILTER_KEYS)}
    return LearnSettings(
        model=str(cfg.model.name),
        arch=_group(ArchSettings, "arch", cfg.arch),
        optim=_group(OptimSettings, "optim", cfg.optim),
        # train.seeds is the job's: it runs each of them as a run of its own seed
        train=_group(
            TrainSettings, "train", cfg.train, frozenset({"seeds"}), seed=int(cfg.seed), device=str(cfg.device)
        ),
        importance=RatioSettings() if importance is None else _group(RatioSettings, "model.importance", importance),
        options=model_of(str(cfg.model.name)).parse_options(own),
        fingerprint=training_fingerprint(_plain(cfg)),
    )
