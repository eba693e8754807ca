"""A run folder's diagnostics: the config's settings, a learned sampler's checkpoint loaded and
checked against the domain, the measurements, then diagnostics.json, its figure and the table."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from gandi.config.groups import DiagnoseSettings
from gandi.config.settings import RunSettings
from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.io import atomic_write_json
from gandi.diagnose.anatomy import Scores
from gandi.diagnose.measure import measure
from gandi.diagnose.settings import diagnose_settings
from gandi.diagnose.table import format_table
from gandi.evaluate.trials import TrialSetup
from gandi.learn.options import SIRSettings
from gandi.learn.ratio.resampling import RatioScorer
from gandi.learn.registry import model_spec
from gandi.learn.training.checkpoint import UnreadableCheckpoint
from gandi.plan.domains import make_planning_domain
from gandi.plan.instances import InstanceStore
from gandi.plan.samplers import Sampler
from gandi.report.diagnose_figure import diagnostics_figure
from gandi.report.sweep_report import save_figure
from gandi.run.planning import instance_dir
from gandi_tasks.base import PlanningDomain

log = logging.getLogger("gandi.diagnose")


def diagnose(run: RunSettings, settings: DiagnoseSettings) -> dict[str, Any]:
    """All measurements of ``gandi.diagnose``'s docstring, for the run's domain, planner and (with
    ``settings.checkpoint``) learned sampler."""
    domain = make_planning_domain(run.domain)
    learned: dict[str, Callable[[], Sampler]] = {}
    rank: Scores | None = None
    if settings.checkpoint is not None:
        model = model_spec(run.model, run.learn.options)
        try:
            loaded = model.load_sampler(settings.checkpoint, run.device)
        except UnreadableCheckpoint as e:  # the user's file: no run folder to recover
            raise CheckpointError(f"diagnose.checkpoint: not a readable checkpoint ({e.reason}) (got {e.path})") from e
        except CheckpointError as e:
            raise CheckpointError(f"diagnose.checkpoint: {e}") from e
        view = model.view(domain, run.learn.options)
        check_checkpoint_fits(settings.checkpoint, loaded, domain, view.width)
        setup = TrialSetup.for_run(run, run.planned, None)
        learned[run.model] = lambda: model.plan_with(domain, loaded, setup)
        if isinstance(loaded, RatioScorer):
            rank = ratio_ranking(loaded, run.learn.options_as(SIRSettings), view.at)
    instances = InstanceStore(domain, instance_dir(run)).get
    out = measure(domain, instances, run.planned, settings, learned, run.seed, rank)
    out["domain"] = domain.name
    if settings.checkpoint is not None:
        out["learned"]["checkpoint"] = settings.checkpoint
    return out


def ratio_ranking(
    scorer: RatioScorer, options: SIRSettings, columns: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> Scores:
    """sir's scores of uninformed draws (``columns``: what the scorer takes of them at a context):
    w_hat, and where the checkpoint holds a feasibility model P_hat and w_hat * P_hat **
    ``model.feasibility_power``."""
    power = options.feasibility_power
    feasibility = None if scorer.feasibility is None else dataclasses.replace(scorer.feasibility, power=1.0)

    def scores(context: np.ndarray, actions: np.ndarray) -> dict[str, np.ndarray]:
        c, a = np.asarray(context)[None], columns(context, np.asarray(actions))[None]
        w = scorer.ratio_many(c, a)[0]
        if feasibility is None:
            return {"ratio": w}
        p = feasibility.many(c, a)[0]
        return {"ratio": w, "feasibility": p, "product": w * p**power}

    return scores


def check_checkpoint_fits(path: str, loaded: Any, domain: PlanningDomain, action_columns: int) -> None:
    """Refuse a sampler checkpoint made for other contexts or actions than ``domain``'s (a toy
    checkpoint on bin packing, an omega-context one on state contexts)."""
    got = (tuple(loaded.context_shape), int(loaded.scaler.dim))
    want = (tuple(domain.context_shape), action_columns)
    if got != want:
        raise CheckpointError(
            f"diagnose.checkpoint: made for contexts of shape {got[0]} and {got[1]} action columns, where "
            f"{domain.name} with these settings has {want[0]} and {want[1]} (got {path!r})"
        )


def run(cfg: DictConfig, workdir: Path) -> dict[str, Any]:
    """The diagnostics of ``cfg`` into ``workdir`` (refusing to replace them without ``overwrite=true``)."""
    settings, measured = diagnose_settings(cfg)  # the one place the Hydra config is read
    path = workdir / "diagnostics.json"
    if path.exists() and not settings.overwrite:
        raise ConfigError(f"{path}: exists; choose another hydra.run.dir, or pass overwrite=true to replace it")
    out = diagnose(settings, measured)
    atomic_write_json(path, out)
    save_figure(diagnostics_figure(out), workdir / "diagnostics.png")
    log.info("\n%s", format_table(out))
    log.info("wrote %s", path)
    return out
