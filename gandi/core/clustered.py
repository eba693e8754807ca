"""Paired differences clustered by dataset and by instance: a crossed bootstrap interval.

A study's paired differences (learned − uniform, one per search) form a D × I × R array: D
datasets (a training set and its net), the same I instances planned by every dataset, R planner
streams per instance. Searches of one instance are correlated (its streams, and the same instance
in every dataset), and so are those of one dataset, so the mean difference's variance has a
dataset term, an instance term and a cell term; resampling searches as if independent misses the
instance term. ``crossed_interval`` resamples datasets and instances crossed (Owen's pigeonhole
bootstrap) for the shape of the interval and takes its scale from the two-way random-effects mean
squares, since the pigeonhole bootstrap has no exact variance for a crossed design (McCullagh
2000) and with D = 3 to 5 datasets the dataset term is known only to a few degrees of freedom.
docs/statistics.md has the method and its measured coverage (benchmarks/interval_coverage.py).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

METHOD = "crossed_bootstrap_generalized_pivot"
DRAWS = 4000
SEED = 20261220
LEVEL = 0.95


class CrossedInterval(NamedTuple):
    """The mean paired difference, its 95% interval and the method that gave it."""

    mean: float
    low: float
    high: float
    method: str


class Components(NamedTuple):
    """Variance components of a cell mean, or their weights in the variance of the mean:
    dataset, instance and cell (dataset × instance interaction and per-search noise)."""

    dataset: float
    instance: float
    cell: float


def crossed_interval(differences: np.ndarray, draws: int = DRAWS, seed: int = SEED) -> CrossedInterval:
    """The mean of ``differences`` (D × I × R, NaN where a search is missing) and its 95% interval.

    The point estimate is the plain mean over the searches present. Each bootstrap draw resamples
    datasets and instances crossed, independently and with replacement (an instance brings all its
    streams), and takes the mean over the searches its picks hold. The draws' deviations, divided
    by their standard deviation, are multiplied by as many draws of the mean's standard error from
    its generalized pivotal quantity (Weerahandi 1993): the unbiased variance (MS_A + MS_B − MS_E)/(D I)
    of the two-way random-effects model of the cell means, each mean square MS_k replaced by
    MS_k·df_k/χ²(df_k) and the sum truncated at zero; the products' 2.5% and 97.5% quantiles, added
    to the mean, are the interval. Why: the bootstrap's own spread counts the cell term about 2.6
    times and shrinks the dataset term by (1 − 1/D), and that term is known to D − 1 degrees of
    freedom only, which normal or Satterthwaite-t quantiles on a corrected scale do not carry at
    D = 3. With missing cells the mean squares come from method-of-moments components. Bounds are
    NaN with fewer than two datasets or instances.
    """
    sums, counts = cell_totals(differences)
    mean = float(sums.sum() / counts.sum())
    present = counts > 0
    weights = counts / counts.sum()
    components = variance_components(np.divide(sums, counts, out=np.zeros_like(sums), where=present), present)
    if not all(math.isfinite(c) for c in components):
        return CrossedInterval(mean, math.nan, math.nan, METHOD)
    rng = np.random.default_rng(seed)
    deviations = crossed_means(sums, counts, draws, rng)
    deviations = deviations - deviations.mean()
    spread = float(deviations.std())
    if spread == 0.0:  # every cell mean alike: no variance to scale
        return CrossedInterval(mean, mean, mean, METHOD)
    errors = pivot_errors(components, weights, present, len(deviations), rng)
    low, high = np.quantile(deviations / spread * errors, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return CrossedInterval(mean, mean + float(low), mean + float(high), METHOD)


def cell_totals(differences: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per (dataset, instance) the sum of the differences present and their count, datasets and
    instances with no search left out; raises ValueError on a wrong shape or no data."""
    values = np.asarray(differences, float)
    if values.ndim != 3:
        raise ValueError(f"differences: expected (datasets, instances, streams), got shape {values.shape}")
    present = ~np.isnan(values)
    counts = present.sum(axis=2).astype(float)
    sums = np.where(present, values, 0.0).sum(axis=2)
    keep_d, keep_i = counts.sum(axis=1) > 0, counts.sum(axis=0) > 0
    if not keep_d.any():
        raise ValueError("differences: no search present")
    return sums[keep_d][:, keep_i], counts[keep_d][:, keep_i]


def resample_counts(rng: np.random.Generator, n: int, draws: int) -> np.ndarray:
    """How many times each of n units is picked in each of ``draws`` resamples with replacement."""
    picks = rng.integers(n, size=(draws, n)) + n * np.arange(draws)[:, None]
    return np.bincount(picks.ravel(), minlength=draws * n).reshape(draws, n).astype(float)


def crossed_means(sums: np.ndarray, counts: np.ndarray, draws: int, rng: np.random.Generator) -> np.ndarray:
    """The pigeonhole bootstrap: per draw, datasets and instances resampled independently, the
    mean over every search of every picked (dataset, instance) cell (NaN draws dropped)."""
    datasets = resample_counts(rng, sums.shape[0], draws)
    instances = resample_counts(rng, sums.shape[1], draws)
    total = ((datasets @ sums) * instances).sum(axis=1)
    searches = ((datasets @ counts) * instances).sum(axis=1)
    kept = searches > 0  # a draw of datasets and instances that share no search
    return total[kept] / searches[kept]


def pair_mean(total: float, pairs: float) -> float:
    """Half the mean squared difference over ``pairs`` ordered pairs (NaN when there are none)."""
    return total / (2.0 * pairs) if pairs > 0 else math.nan


def variance_components(means: np.ndarray, present: np.ndarray) -> Components:
    """Method-of-moments components from the cell means: half the mean squared difference of two
    cells is instance + cell in one dataset, dataset + cell in one instance, all three across both.
    On complete data these are the two-way ANOVA estimates (MS_A − MS_E)/I, (MS_B − MS_E)/D, MS_E."""
    y = np.where(present, means, 0.0)
    squares = y * y
    n_d, n_i = present.sum(axis=1), present.sum(axis=0)
    n = float(present.sum())
    # over ordered pairs, sum (y - y')^2 = 2 m sum y^2 - 2 (sum y)^2 for any group of m cells
    rows = float((2 * n_d * squares.sum(axis=1) - 2 * y.sum(axis=1) ** 2).sum())
    columns = float((2 * n_i * squares.sum(axis=0) - 2 * y.sum(axis=0) ** 2).sum())
    everything = float(2 * n * squares.sum() - 2 * y.sum() ** 2)
    row_pairs, column_pairs = float((n_d * (n_d - 1)).sum()), float((n_i * (n_i - 1)).sum())
    same_dataset = pair_mean(rows, row_pairs)
    same_instance = pair_mean(columns, column_pairs)
    apart = pair_mean(everything - rows - columns, n * (n - 1) - row_pairs - column_pairs)
    return Components(apart - same_dataset, apart - same_instance, same_dataset + same_instance - apart)


def variance_weights(weights: np.ndarray) -> Components:
    """What each component weighs in the variance of the mean of the cells with these weights
    (summing to 1): on complete data 1/D, 1/I and 1/(D I)."""
    return Components(
        float((weights.sum(axis=1) ** 2).sum()), float((weights.sum(axis=0) ** 2).sum()), float((weights**2).sum())
    )


def mean_squares(components: Components, weights: np.ndarray, present: np.ndarray) -> np.ndarray:
    """The variance of the mean as a sum of mean squares: rows (coefficient, mean square, degrees
    of freedom) for datasets, instances and the residual. On complete data these are the two-way
    ANOVA's, with coefficients 1/(D I), 1/(D I), −1/(D I); with missing cells, the mean squares a
    complete design with the same numbers of datasets, instances and cells would have."""
    datasets, instances = present.shape
    n = float(present.sum())
    w = variance_weights(weights)
    a, b = w.dataset * datasets / n, w.instance * instances / n
    return np.array(
        [
            (a, n / datasets * components.dataset + components.cell, datasets - 1),
            (b, n / instances * components.instance + components.cell, instances - 1),
            (w.cell - a - b, components.cell, max(n - datasets - instances + 1, 1.0)),
        ]
    )


def pivot_errors(
    components: Components, weights: np.ndarray, present: np.ndarray, draws: int, rng: np.random.Generator
) -> np.ndarray:
    """Draws of the mean's standard error from its generalized pivotal quantity: each observed
    mean square s with f degrees of freedom becomes s·f/χ²(f), the combination truncated at zero."""
    coefficient, square, df = mean_squares(components, weights, present).T
    chi2 = rng.chisquare(df[:, None], size=(3, draws))
    variance = (coefficient * np.maximum(square, 0.0) * df) @ (1.0 / chi2)
    return np.sqrt(np.maximum(variance, 0.0))
