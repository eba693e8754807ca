"""What a learned scorer sees of a planner action: its ``ActionView``.

Learned samplers model the continuous columns of an action (``learned_actions``), and sir's
ratio scores those by default, a staged sampler's first stage only (stow's placement). With
``model.score_choice`` sir scores the whole action instead, the discrete choice included
(reconfiguration: which obstacle moves): by the domain's relational view of a candidate
(``DomainBase.choice_view``, e.g. the chosen obstacle and the placement in the target's frame)
where it declares one, else by the choice one-hot beside the continuous columns. A view maps
(contexts (n, ...), actions (n, d)) to rows (n, w) inside its box [low, high], which the nets'
``ActionScaler`` maps to [-1, 1].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gandi.core.errors import ConfigError
from gandi.plan.data import ActionScaler
from gandi.plan.samplers import learned_actions
from gandi_tasks.base import PlanningDomain, offers


@dataclass(frozen=True)
class ActionView:
    """The rows a scorer takes of planner actions at their contexts, and their box."""

    low: np.ndarray
    high: np.ndarray
    rows: Callable[[np.ndarray, np.ndarray], np.ndarray]  # (contexts (n, ...), actions (n, d)) -> (n, w)

    @property
    def scaler(self) -> ActionScaler:
        return ActionScaler(self.low, self.high)

    @property
    def width(self) -> int:
        return len(self.low)

    def at(self, context: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The rows of ``actions`` (n, d), all drawn at one ``context``."""
        contexts = np.broadcast_to(np.asarray(context)[None], (len(actions), *np.shape(context)))
        return self.rows(contexts, actions)


def learned_view(domain: PlanningDomain, width: int | None = None) -> ActionView:
    """The continuous columns learned samplers model, the first ``width`` of them where given."""
    fitted = slice(None, width)
    return ActionView(
        np.asarray(domain.action_low, float)[fitted],
        np.asarray(domain.action_high, float)[fitted],
        lambda contexts, actions: learned_actions(domain, actions)[:, fitted],
    )


def whole_action_view(domain: PlanningDomain) -> ActionView:
    """The whole action, its discrete choice included: the domain's ``choice_view`` where it
    offers one, else the choice one-hot, then the continuous columns."""
    n = domain.n_choices
    if n is None:
        raise ConfigError(
            f"model.score_choice: {domain.name} has no discrete choice in its actions to score; "
            "set model.score_choice=false"
        )
    if offers(domain, "choice_view"):
        low, high = domain.choice_view_box()
        return ActionView(np.asarray(low, float), np.asarray(high, float), domain.choice_view)
    low = np.concatenate([np.zeros(n), np.asarray(domain.action_low, float)])
    high = np.concatenate([np.ones(n), np.asarray(domain.action_high, float)])

    def rows(contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        choice = np.asarray(actions[:, 0]).astype(int)
        return np.concatenate([np.eye(n)[choice], actions[:, 1:]], axis=1)

    return ActionView(low, high, rows)
