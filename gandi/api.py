"""What a researcher imports to use a trained sampler in their own planner.

``load_run(folder)`` reads a finished run folder of a planning domain: its config (migrated to
today's keys), its domain, its planner, and the checkpoint its evaluation planned with (sir's
``checkpoints/sir.pt``, or the epoch selection chose; another ``epoch_XXX.pt`` by name). Then
``sampler()`` gives ``sample(context, k, rng)``, and ``plan(instance, rng)`` runs the run's
planner (Algorithm 1) on an instance of its domain with that sampler. No Hydra is imported.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from omegaconf import OmegaConf

from gandi.config.identity import migrated
from gandi.config.settings import RunSettings
from gandi.core.errors import ConfigError
from gandi.evaluate.trials import TrialSetup
from gandi.learn.registry import model_spec
from gandi.learn.training.callbacks import epoch_checkpoint_name
from gandi.plan.domains import is_planned, make_planning_domain
from gandi.plan.search import PlannerSettings, Sampler, SearchResult
from gandi_tasks.base import PlanningDomain

__all__ = ["TrainedRun", "load_run"]


@dataclass(frozen=True)
class TrainedRun:
    """A finished run's trained sampler, with the domain and planner it was evaluated with."""

    folder: Path
    settings: RunSettings
    domain: PlanningDomain
    checkpoint: Path
    loaded: Any  # what the model's ``load_sampler`` made of the checkpoint (nets, scalers)

    @property
    def planner(self) -> PlannerSettings:
        return self.settings.planned

    def sampler(self) -> Sampler:
        """A fresh sampler (its own buffers): ``sample(context, k, rng)`` gives k actions for a
        context of ``domain.context(instance, state)``."""
        setup = TrialSetup.for_run(self.settings, self.planner, None)
        return model_spec(self.settings.model, self.settings.learn.options).plan_with(self.domain, self.loaded, setup)

    def instance(self, seed: int) -> Any:
        """The domain's instance for ``seed`` (the run evaluated seeds ``eval.seed_start`` on)."""
        return self.domain.instance(seed)

    def plan(self, instance: Any, rng: np.random.Generator, sampler: Sampler | None = None) -> SearchResult:
        """Plan ``instance`` with the run's planner and this run's sampler (or ``sampler``)."""
        return self.planner.plan(self.domain, instance, sampler or self.sampler(), rng)


def load_run(folder: str | Path, checkpoint: str | Path | None = None, device: str = "cpu") -> TrainedRun:
    """The trained sampler of the finished run in ``folder`` (a ConfigError names what is missing)."""
    folder = Path(folder)
    config_path = folder / "config_resolved.yaml"
    if not config_path.is_file():
        raise ConfigError(f"{config_path}: no such file, so {folder} is not a run folder")
    plain = migrated(cast(dict[str, Any], OmegaConf.to_container(OmegaConf.load(config_path), resolve=True)))
    if not is_planned(plain["domain"]["name"]):
        raise ConfigError(f"{config_path}: domain {plain['domain']['name']!r} is not planned, so it has no planner")
    settings = RunSettings.from_config(OmegaConf.create(plain))
    spec = model_spec(settings.model, settings.learn.options)
    if spec.targets is None:
        raise ConfigError(f"{config_path}: model {settings.model!r} is not trained; it has no checkpoint")
    path = Path(checkpoint) if checkpoint is not None else _evaluated_checkpoint(folder, spec.checkpoint)
    return TrainedRun(
        folder, settings, make_planning_domain(settings.domain), path, spec.load_sampler(str(path), device)
    )


def _evaluated_checkpoint(folder: Path, own_file: str | None) -> Path:
    """The checkpoint the run's evaluation planned with: the model's own file, or the chosen epoch's."""
    if own_file is not None:
        return folder / "checkpoints" / own_file
    results = folder / "results.json"
    epoch = json.loads(results.read_text()).get("chosen_epoch") if results.is_file() else None
    if epoch is None:
        raise ConfigError(f"{results}: no chosen_epoch (an unfinished run?); name the checkpoint to load")
    return folder / "checkpoints" / epoch_checkpoint_name(int(epoch))
