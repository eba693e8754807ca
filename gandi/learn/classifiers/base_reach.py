"""A learned base proposal for stow's base search (``domain.base_proposal=learned``).

The uniform stow sampler tries up to ``tries`` uniform bases per placement until one reaches it.
A try is a seed-table lookup, free where the base is out of the arm's reach, and otherwise an
IK call and a collision check (an arm check). Every try is a labelled sample of the unstated
constraint the paper credits the learned samplers' win in stow to: that the base reach the
placement. Experience keeps them (``Episode.base_tries``). ``gandi.learn.ratio.ratio_fit`` fits
P_hat(reached | obstacles, placement, base) on them with sir's ratio, a classifier as
``gandi.learn.classifiers.feasibility``'s, into its checkpoint; ``base_ranking`` orders uniform bases by
it: the search tries the most promising first, with the same maximum tries.
"""

from __future__ import annotations

import numpy as np

from gandi.learn.classifiers.feasibility import FeasibilityScorer
from gandi_tasks.base import BaseOrder


def base_ranking(reach: FeasibilityScorer) -> BaseOrder:
    """Uniform bases ordered by P_hat(reached), the most promising first (ties: drawn order)."""

    def order(obstacles: np.ndarray, placement: np.ndarray, bases: np.ndarray) -> np.ndarray:
        actions = np.hstack([np.broadcast_to(placement, (len(bases), 2)), bases])[None]
        p = reach.many(np.asarray(obstacles, float).reshape(1, -1), actions)[0]
        return bases[np.argsort(-p, kind="stable")]

    return order
