"""What ``gandi.diagnose`` measures, read from the composed config, and the solver that decides dead ends."""

from __future__ import annotations

from omegaconf import DictConfig

from gandi.config.groups import DiagnoseSettings
from gandi.config.settings import RunSettings
from gandi.config.validation import validate
from gandi.core.errors import ConfigError
from gandi.learn.registry import model_spec
from gandi.plan.domains import planned_spec
from gandi.plan.search import PlannerSettings
from gandi.plan.solvability import SolverSettings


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
    settings = DiagnoseSettings.from_group(run.resolved["diagnose"])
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
