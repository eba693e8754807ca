"""A learned base proposal for stow's base search (``domain.base_proposal=learned``).

The uniform stow sampler tries up to ``tries`` uniform bases per placement until one reaches it.
A try is a seed-table lookup, free where the base is out of the arm's reach, and otherwise an
IK call and a collision check (an arm check). Every try is a labelled sample of the unstated
constraint the paper credits the learned samplers' win in stow to: that the base reach the
placement. Experience keeps them (``Episode.base_tries``); this module fits P_hat(reached |
obstacles, placement, base) on them, a classifier as ``gandi.learn.feasibility``'s, and ranks
uniform bases by it (``base_ranking``): the search tries the most promising first, with the
same maximum tries. It goes into sir's checkpoint beside the ratio.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gandi.learn.feasibility import FeasibilityModule, FeasibilityScorer, fit_feasibility
from gandi.learn.options import FeasibilitySettings, NetSpec
from gandi.learn.settings import LearnSettings
from gandi.learn.training_job import BaseTries
from gandi.plan.data import ContextScaler, scalers_from_meta, scalers_to_meta

# (obstacles (n, 2), placement (2,), uniform bases (m, 2)) -> the bases to try, in order (gandi_tasks.stow)
BaseOrder = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def fit_base_reach(tries: BaseTries, settings: LearnSettings, logger: Any) -> tuple[FeasibilityScorer, dict[str, Any]]:
    """The reach classifier fit on ``tries``, as a scorer, and its summary (held-out AUC, ...)."""
    draws = tries.draws
    context_scaler = ContextScaler.fit(draws.contexts)
    spec = settings.arch.ratio(draws.actions.shape[1], tuple(draws.contexts.shape[1:]))
    module, summary = fit_feasibility(
        spec,
        draws,
        tries.scaler,
        context_scaler,
        FeasibilitySettings(),
        settings.train.seed,
        logger,
        settings.train.progress_every_seconds,
        settings.train.device,
        name="base_reach",
    )
    return FeasibilityScorer(module, tries.scaler, context_scaler, device=settings.train.device), summary


def base_ranking(reach: FeasibilityScorer) -> BaseOrder:
    """Uniform bases ordered by P_hat(reached), the most promising first (ties: drawn order)."""

    def order(obstacles: np.ndarray, placement: np.ndarray, bases: np.ndarray) -> np.ndarray:
        actions = np.hstack([np.broadcast_to(placement, (len(bases), 2)), bases])[None]
        p = reach.many(np.asarray(obstacles, float).reshape(1, -1), actions)[0]
        return bases[np.argsort(-p, kind="stable")]

    return order


def reach_entry(reach: FeasibilityScorer) -> dict[str, Any]:
    """The reach model as a checkpoint entry."""
    return {
        "module": reach.module.state_dict(),
        "spec": reach.module.net.spec.to_dict(),
        "meta": scalers_to_meta(reach.scaler, reach.context_scaler),
    }


def reach_from_entry(entry: dict[str, Any], device: str = "cpu") -> FeasibilityScorer:
    """The inverse of ``reach_entry``; a bad entry raises KeyError, RuntimeError or TypeError."""
    module = FeasibilityModule(NetSpec.from_dict(entry["spec"]))
    module.load_state_dict(entry["module"])
    scaler, context_scaler = scalers_from_meta(entry["meta"])
    return FeasibilityScorer(module, scaler, context_scaler, device=device)
