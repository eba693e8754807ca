"""What ``gandi.diagnose`` measures, read from the composed config, and the solver that decides dead ends."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import ConfigError
from gandi.learn.registry import model_spec
from gandi.plan.domains import planned_spec
from gandi.plan.search import PlannerSettings
from gandi.plan.solvability import SolverSettings


@dataclass(frozen=True)
class DiagnoseSettings:
    """What the diagnostics measure (the ``diagnose`` group)."""

    instances: int
    seed_start: int
    budgets: list[int]  # count budgets for uniform_success_by_budget (the configured one included)
    draws_per_state: int  # actions each sampler draws at a rollout state
    classify_per_state: int  # of their feasible ones, how many are judged live or dead
    max_depth: int  # rollout states deeper than this are not measured
    solver_samples: int
    checkpoint: str | None

    @classmethod
    def from_group(cls, d: Mapping[str, Any], configured_budget: int) -> DiagnoseSettings:
        """From the plain ``diagnose`` group (its numbers' ranges checked with the config's,
        ``gandi.config.inputs``) and the planner's count budget."""
        budgets = (
            [max(1, round(configured_budget * f)) for f in (0.25, 0.5, 1, 2, 4)]
            if d["budgets"] is None
            else list(d["budgets"])
        )
        checkpoint = None if d["checkpoint"] is None else str(d["checkpoint"])
        if checkpoint is not None and not Path(checkpoint).is_file():
            raise ConfigError(f"diagnose.checkpoint: no such file (got {checkpoint!r})")
        return cls(
            int(d["instances"]),
            int(d["seed_start"]),
            sorted(set(budgets) | {configured_budget}),
            int(d["draws_per_state"]),
            int(d["classify_per_state"]),
            int(d["max_depth"]),
            int(d["solver_samples"]),
            checkpoint,
        )


def diagnose_settings(cfg: DictConfig) -> tuple[RunSettings, DiagnoseSettings]:
    """The composed config as the run's and the diagnostics' settings, checked."""
    validate(cfg)
    planned_spec(str(cfg.domain.name))  # gandi.diagnose takes only those
    run = RunSettings.from_config(cfg)
    budget = run.planned.budget
    if budget.max_samples is None or budget.seconds is not None:
        raise ConfigError(
            f"planner.budget: gandi.diagnose needs a count budget, planner.budget.max_samples set "
            f"and planner.budget.seconds=null (got max_samples={budget.max_samples}, "
            f"seconds={budget.seconds})"
        )
    settings = DiagnoseSettings.from_group(run.resolved["diagnose"], int(budget.max_samples))
    if settings.checkpoint is not None and not model_spec(run.model).trained:
        raise ConfigError(
            f"model: diagnose.checkpoint is set, so model= must name the trained sampler it holds (got {run.model!r})"
        )
    return run, settings


def solver_settings(planner: PlannerSettings, max_samples: int) -> SolverSettings:
    """The solver searches as the planner does, but always backtracks: a strict depth-first
    search would make its verdicts hang on its first descent (then dfs, penalty 1)."""
    if planner.policy == "dfs_strict" or (planner.policy == "dfs" and planner.reconsider_penalty <= 0):
        return SolverSettings("dfs", planner.k, 1.0, max_samples)
    return SolverSettings(planner.policy, planner.k, planner.reconsider_penalty, max_samples)
