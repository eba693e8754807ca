"""A run's settings as plain dataclasses: the one boundary between Hydra and the rest.

The entry points (``gandi.main``, ``gandi.diagnose``) turn the composed config into a
``RunSettings`` once (``RunSettings.from_config``, after ``gandi.config.validation.validate``); training,
collection, selection, evaluation and the toy take these, so each can be called with no Hydra
in the call chain (build the dataclasses by hand). Each dataclass mirrors one config group,
ready to back a structured config.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import DictConfig, OmegaConf

from gandi.config.groups import CollectSettings, EvalSettings
from gandi.config.identity import training_fingerprint
from gandi.core.errors import ConfigError
from gandi.learn.options import ArchSettings, OptimSettings, RatioSettings
from gandi.learn.registry import model_spec
from gandi.learn.settings import LearnSettings, TrainSettings
from gandi.plan.domains import PLANNING_DOMAINS
from gandi.plan.search import PlannerSettings


@dataclass(frozen=True)
class RunSettings:
    """One run of ``gandi.main`` (or ``gandi.diagnose``)."""

    domain: Mapping[str, Any]  # the domain group as plain values (gandi.plan.domains builds from it)
    planner: PlannerSettings | None  # None for a domain that is not planned (the toy)
    learn: LearnSettings
    eval: EvalSettings = EvalSettings()
    collect: CollectSettings = CollectSettings()
    seed: int = 0
    device: str = "cpu"
    stage: str = "all"  # all | collect | train (collect and train, no selection or evaluation)
    planner_config: Mapping[str, Any] = field(default_factory=dict)  # as configured: the experience cache's key

    @property
    def model(self) -> str:
        return self.learn.model

    @property
    def episodes(self) -> int | None:
        return self.learn.train.episodes

    @property
    def planned(self) -> PlannerSettings:
        """The planner of a planning domain's run (``planner`` is None for the toy)."""
        if self.planner is None:
            raise ConfigError(f"domain.name: {self.domain['name']!r} is not planned, so the run has no planner")
        return self.planner

    @classmethod
    def from_config(cls, cfg: DictConfig) -> RunSettings:
        """The composed config as settings (its values checked by gandi.config.validation.validate first)."""
        planner = _plain(cfg.planner)
        planned = cfg.domain.name in PLANNING_DOMAINS
        return cls(
            domain=_plain(cfg.domain),
            planner=PlannerSettings.from_config(planner) if planned else None,
            learn=learn_settings(cfg),
            eval=_group(EvalSettings, "eval", cfg.eval),
            collect=_group(CollectSettings, "collect", cfg.collect),
            seed=int(cfg.seed),
            device=str(cfg.device),
            stage=str(cfg.stage),
            planner_config=planner,
        )


def _plain(node: Any) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]


def _group(cls: type, key: str, node: Any) -> Any:
    """``cls`` from the config group ``key``, refusing keys it does not have."""
    values = _plain(node)
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}: not a key of {key}; its keys are {', '.join(sorted(known))}")
    return cls(**values)


def arch_settings(cfg: DictConfig) -> ArchSettings:
    a = cfg.arch
    return ArchSettings(
        kind=a.kind,
        noise_dim=int(a.noise_dim),
        d_hidden=tuple(a.d_hidden),
        g_hidden=tuple(a.g_hidden),
        w_hidden=tuple(a.w_hidden),
        activation=a.activation,
        d_activation=a.d_activation,
        conv_filters=int(a.conv_filters),
        init=str(a.init),
    )


def optim_settings(cfg: DictConfig) -> OptimSettings:
    o = cfg.optim
    return OptimSettings(
        name=o.name,
        d_lr=float(o.d_lr),
        g_lr=float(o.g_lr),
        betas=tuple(o.betas),
        ema_decay=None if o.ema_decay is None else float(o.ema_decay),
    )


def train_settings(cfg: DictConfig) -> TrainSettings:
    t = cfg.train
    return TrainSettings(
        seed=int(cfg.seed),
        device=str(cfg.device),
        episodes=t.episodes,
        batch_size=int(t.batch_size),
        max_epochs=t.max_epochs,
        max_steps=t.max_steps,
        checkpoint_every=t.checkpoint_every,
        last_every_seconds=float(t.last_every_seconds),
        progress_every_seconds=float(t.progress_every_seconds),
        figure_every=int(t.figure_every),
        histograms=bool(t.histograms),
        histogram_every=int(t.histogram_every),
    )


def learn_settings(cfg: DictConfig) -> LearnSettings:
    importance = OmegaConf.select(cfg, "model.importance")
    own = {k: v for k, v in _plain(cfg.model).items() if k not in ("name", "importance")}
    parse = model_spec(str(cfg.model.name)).options
    return LearnSettings(
        model=str(cfg.model.name),
        arch=arch_settings(cfg),
        optim=optim_settings(cfg),
        train=train_settings(cfg),
        importance=RatioSettings() if importance is None else _group(RatioSettings, "model.importance", importance),
        options=None if parse is None else parse(own),
        fingerprint=training_fingerprint(_plain(cfg)),
    )
