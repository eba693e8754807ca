"""How sharply sir's ratio picks among a node's candidates, and the temperature that sets it.

At a node sir keeps k of M·k uniform candidates, drawn in proportion to w_hat ** (1 / tau)
(``gandi.learn.ratio.resampling``). The effective share of candidates that carry the draw,
(Σw)² / (n Σw²) over one node's n candidates, says how much the ratio steers there: 1 is a
flat ratio (uniform's draws), 1/n one candidate taking all. ``candidate_ess_share`` measures its
mean over the training contexts with uniform candidates in the action box, and
``calibrated_temperature`` finds the tau that brings it to a target (``model.target_ess``), so a
ratio that learned little is sharpened and a peaked one flattened, from training data alone.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from gandi.learn.ratio.importance import RatioModule

CONTEXTS = 256  # training contexts the share is measured at, at most
TEMPERATURES = (0.125, 8.0)  # the range the calibration searches


def unit_box_draws(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """n uniform actions in the nets' action box [-1, 1]^dim (``gandi.plan.data.ActionScaler.to_unit``)."""
    return 2.0 * rng.random((n, dim)) - 1.0


def candidate_weights(
    ratio: RatioModule, contexts: torch.Tensor, candidates: int, rng: np.random.Generator
) -> np.ndarray:
    """w_hat (m, candidates) of uniform actions in the box at up to ``CONTEXTS`` distinct rows of ``contexts``."""
    flat = contexts.reshape(len(contexts), -1)
    distinct = torch.unique(flat, dim=0)
    rows = distinct[rng.permutation(len(distinct))[:CONTEXTS]] if len(distinct) > CONTEXTS else distinct
    m, d = len(rows), ratio.net.spec.in_dim
    actions = torch.as_tensor(unit_box_draws(m * candidates, d, rng), dtype=torch.float32)
    context = rows.repeat_interleave(candidates, dim=0).reshape(m * candidates, *contexts.shape[1:])
    with torch.no_grad():
        return ratio.weights(actions, context).cpu().numpy().astype(np.float64).reshape(m, candidates)


def ess_share(weights: np.ndarray, temperature: float = 1.0) -> float:
    """The mean over rows of (Σw)² / (n Σw²) for w ** (1 / temperature); a row without a
    positive weight counts 1 (sir falls back to uniform draws there)."""
    peak = weights.max(axis=1, keepdims=True)
    ok = peak[:, 0] > 0
    shares = np.ones(len(weights))
    w = (weights[ok] / peak[ok]) ** (1.0 / temperature)
    shares[ok] = w.sum(axis=1) ** 2 / (weights.shape[1] * (w**2).sum(axis=1))
    return float(shares.mean())


def calibrated_temperature(weights: np.ndarray, target: float, steps: int = 40) -> float:
    """The temperature whose ``ess_share`` is ``target`` (bisection on log tau; the share grows
    with tau), clipped to ``TEMPERATURES``."""
    low, high = (math.log(t) for t in TEMPERATURES)
    if ess_share(weights, TEMPERATURES[0]) >= target:
        return TEMPERATURES[0]
    if ess_share(weights, TEMPERATURES[1]) <= target:
        return TEMPERATURES[1]
    for _ in range(steps):
        mid = 0.5 * (low + high)
        if ess_share(weights, math.exp(mid)) < target:
            low = mid
        else:
            high = mid
    return round(math.exp(0.5 * (low + high)), 4)
