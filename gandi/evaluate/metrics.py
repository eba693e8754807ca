"""Sample-based distances and ratio errors used to judge a learned sampler or ratio."""

from __future__ import annotations

import numpy as np


def mmd_rbf(x: np.ndarray, y: np.ndarray, bandwidth: float) -> float:
    """Maximum mean discrepancy (biased V-statistic, square-rooted) with the Gaussian kernel
    k(a, b) = exp(-|a - b|^2 / (2 * bandwidth^2)). 0 iff the samples coincide in distribution."""
    x, y = np.asarray(x, float), np.asarray(y, float)

    def mean_kernel(a: np.ndarray, b: np.ndarray) -> float:
        d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        return float(np.exp(-np.maximum(d2, 0.0) / (2.0 * bandwidth**2)).mean())

    mmd2 = mean_kernel(x, x) + mean_kernel(y, y) - 2.0 * mean_kernel(x, y)
    return float(np.sqrt(max(mmd2, 0.0)))


def energy_distance(x: np.ndarray, y: np.ndarray) -> float:
    """Energy distance 2E|X - Y| - E|X - X'| - E|Y - Y'| (V-statistic): parameter-free, 0 iff
    the two distributions are equal."""
    x, y = np.asarray(x, float), np.asarray(y, float)

    def mean_dist(a: np.ndarray, b: np.ndarray) -> float:
        d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        return float(np.sqrt(np.maximum(d2, 0.0)).mean())

    return max(2.0 * mean_dist(x, y) - mean_dist(x, x) - mean_dist(y, y), 0.0)


def ratio_nmse(w_hat: np.ndarray, w: np.ndarray) -> float:
    """Normalised squared error of a ratio on points drawn from q: E_q[(w_hat - w)^2] / E_q[w^2].

    The numerator is the paper's LSIF target J(w_hat); 0 is exact, 1 is as bad as w_hat = 0.
    """
    w_hat, w = np.asarray(w_hat, float), np.asarray(w, float)
    return float(np.mean((w_hat - w) ** 2) / np.mean(w**2))
