"""How often the crossed interval of gandi.core.clustered covers the true mean paired difference.

A simulated study is D datasets × I instances × R planner streams of paired searches, learned
against uniform, each a success or a failure. Per instance a difficulty on the logit scale is
shared by both samplers; the learned sampler's logit adds the sampler effect, a dataset effect,
an instance × sampler interaction and a dataset × instance interaction; each stream is a
Bernoulli draw. Under a count budget the uniform searches of an instance and stream are the same
in every dataset (``shared_uniform``); under a time budget each dataset runs its own. The truth
is the population mean difference over new datasets and new instances, by Gauss-Hermite
integration (checked against a large Monte Carlo), not from the studies.

Per setting it prints the coverage of the 95% intervals of: the former two-level bootstrap
(datasets, then searches as if independent: the report's interval until 2026-12-24); the plain
crossed bootstrap; the crossed bootstrap rescaled to the unbiased variance with normal quantiles
(moment_z) and with Satterthwaite-t quantiles (moment_t), the alternatives rejected; and
``crossed_interval`` (the generalized pivot). Then the mean widths of crossed_interval and
moment_t, the standard deviation of the point estimate over the studies, and the shares of the
mean's variance from the dataset, instance and cell terms. About 35 s on one core.

Run: python benchmarks/interval_coverage.py [--studies 1000] [--draws 1000] [--settings typical,dataset]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np

from gandi.core.clustered import (
    Components,
    cell_totals,
    crossed_interval,
    crossed_means,
    mean_squares,
    variance_components,
    variance_weights,
)

SEED = 20261221
Z = 1.959963984540054  # the standard normal's 0.975 quantile


@dataclass(frozen=True)
class Setting:
    """A generative model of paired studies; logit-scale effects, standard deviations as sd."""

    name: str
    uniform_logit: float  # the uniform sampler's logit at an instance of average difficulty
    difficulty_sd: float  # instance difficulty, shared by both samplers
    effect: float  # the learned sampler's mean logit shift
    dataset_sd: float  # a dataset's shift of the learned logit
    interaction_sd: float  # instance × sampler: an instance's own shift of the learned logit
    cell_sd: float  # dataset × instance
    shared_uniform: bool = True  # uniform searches identical across datasets (count budget)
    datasets: int = 5
    instances: int = 100
    streams: int = 3
    missing: float = 0.0  # share of (dataset, instance) cells with no search

    def describe(self) -> str:
        uniform = "shared" if self.shared_uniform else "own"
        return (
            f"D={self.datasets} I={self.instances} R={self.streams} logit_u={self.uniform_logit:g} "
            f"sd_difficulty={self.difficulty_sd:g} effect={self.effect:g} sd_dataset={self.dataset_sd:g} "
            f"sd_instance_x_sampler={self.interaction_sd:g} sd_dataset_x_instance={self.cell_sd:g} "
            f"uniform={uniform}" + (f" missing={self.missing:g}" if self.missing else "")
        )


SETTINGS = {
    # a time budget (each dataset its own uniform searches) and weak instance effects: the cell
    # (per-search) term is the largest, where the plain crossed bootstrap over-covers
    "noise": Setting("noise", 0.0, 1.0, 0.3, 0.2, 0.0, 0.2, shared_uniform=False),
    # the same with one stream per instance: the cell term dominates
    "noise_r1": Setting("noise_r1", 0.0, 1.0, 0.3, 0.2, 0.0, 0.2, shared_uniform=False, streams=1),
    "typical": Setting("typical", 0.0, 1.5, 0.5, 0.4, 0.5, 0.3),
    # a sizeable dataset effect: with D = 5 the dataset term dominates
    "dataset": Setting("dataset", 0.5, 1.5, 0.5, 0.6, 0.3, 0.3),
    # low success rates, wide difficulty and a strong instance × sampler interaction
    "hard": Setting("hard", -1.5, 2.0, 1.0, 0.4, 1.0, 0.5),
    # datasets whose instance sets differ (a fifth of the cells missing), two streams
    "unbalanced": Setting("unbalanced", 0.0, 1.5, 0.5, 0.4, 0.5, 0.3, streams=2, missing=0.2),
    # three datasets, the smallest study the project runs
    "typical_d3": Setting("typical_d3", 0.0, 1.5, 0.5, 0.4, 0.5, 0.3, datasets=3),
    "dataset_d3": Setting("dataset_d3", 0.5, 1.5, 0.5, 0.6, 0.3, 0.3, datasets=3),
}


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def simulate_studies(setting: Setting, studies: int, rng: np.random.Generator) -> np.ndarray:
    """Paired differences (studies, D, I, R): learned − uniform per search, NaN where missing."""
    s, d, i, r = studies, setting.datasets, setting.instances, setting.streams
    uniform_logit = setting.uniform_logit + setting.difficulty_sd * rng.standard_normal((s, 1, i))
    learned_logit = (
        uniform_logit
        + setting.effect
        + setting.dataset_sd * rng.standard_normal((s, d, 1))
        + setting.interaction_sd * rng.standard_normal((s, 1, i))
        + setting.cell_sd * rng.standard_normal((s, d, i))
    )
    uniform_shape = (s, 1, i, r) if setting.shared_uniform else (s, d, i, r)
    uniform = rng.random(uniform_shape) < sigmoid(uniform_logit)[..., None]
    learned = rng.random((s, d, i, r)) < sigmoid(learned_logit)[..., None]
    differences = learned.astype(float) - uniform.astype(float)
    if setting.missing:
        differences[rng.random((s, d, i)) < setting.missing] = np.nan
    return differences


def true_difference(setting: Setting, nodes: int = 96) -> float:
    """E[sigmoid(learned logit) − sigmoid(uniform logit)] over instances and datasets, by
    Gauss-Hermite: the learned logit's extra effects sum to one normal."""
    x, w = np.polynomial.hermite_e.hermegauss(nodes)
    w = w / w.sum()
    extra = np.sqrt(setting.dataset_sd**2 + setting.interaction_sd**2 + setting.cell_sd**2)
    uniform = setting.uniform_logit + setting.difficulty_sd * x
    learned = sigmoid(uniform[:, None] + setting.effect + extra * x[None, :]) @ w
    return float(w @ (learned - sigmoid(uniform)))


def monte_carlo_difference(setting: Setting, draws: int, rng: np.random.Generator) -> float:
    """The same truth by plain Monte Carlo over new instances and datasets: the check of the integral."""
    uniform = setting.uniform_logit + setting.difficulty_sd * rng.standard_normal(draws)
    extra = rng.standard_normal((3, draws)).T @ np.array([setting.dataset_sd, setting.interaction_sd, setting.cell_sd])
    return float(np.mean(sigmoid(uniform + setting.effect + extra) - sigmoid(uniform)))


def two_level_interval(differences: np.ndarray, draws: int, seed: int) -> tuple[float, float]:
    """The current report's scheme: datasets resampled, then each one's searches as if independent."""
    rng = np.random.default_rng(seed)
    rows = [row[~np.isnan(row)] for row in differences.reshape(differences.shape[0], -1)]
    inner = np.stack([row[rng.integers(len(row), size=(draws, len(row)))].mean(axis=1) for row in rows])
    picked = rng.integers(len(rows), size=(draws, len(rows)))
    means = inner[picked, np.arange(draws)[:, None]].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return float(low), float(high)


def t_quantile(p: float, df: float) -> float:
    """Student's t quantile for p in [0.5, 1) and real df >= 1, by bisection on the tail."""
    tail, low, high = 1.0 - p, 0.0, 16.0
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if t_tail(middle, min(df, 1e6)) > tail else (low, middle)
    return 0.5 * (low + high)


def t_tail(t: float, df: float) -> float:
    """P(T > t) for t >= 0: half the regularised incomplete beta I_x(df/2, 1/2) at x = df/(df + t²)."""
    a, b, x = df / 2.0, 0.5, df / (df + t * t)
    if x >= 1.0:
        return 0.5
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return 0.5 * front * beta_fraction(a, b, x) / a
    return 0.5 * (1.0 - front * beta_fraction(b, a, 1.0 - x) / b)


def beta_fraction(a: float, b: float, x: float) -> float:
    """The incomplete beta's continued fraction (modified Lentz)."""
    tiny, c = 1e-300, 1.0
    d = 1.0 / max(abs(1.0 - (a + b) * x / (a + 1.0)), tiny)
    result = d
    for m in range(1, 300):
        for numerator in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            result *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return result


def satterthwaite_df(rows: np.ndarray) -> float:
    """Satterthwaite's degrees of freedom of a sum of (coefficient, mean square, df) rows, at least 1."""
    coefficient, square, df = rows.T
    terms = coefficient * square
    return max(float(terms.sum() ** 2 / (terms**2 / df).sum()), 1.0)


def crossed_variants(differences: np.ndarray, draws: int, seed: int) -> dict[str, tuple[float, float]]:
    """The rejected alternatives from the same pieces: the plain crossed bootstrap's percentile
    interval; its deviations rescaled to the unbiased variance (normal quantiles, ``moment_z``);
    and the same widened by t/z with Satterthwaite's df from the components truncated at zero
    (``moment_t``; when the unbiased variance is not positive, the truncated one)."""
    sums, counts = cell_totals(differences)
    mean = float(sums.sum() / counts.sum())
    means = crossed_means(sums, counts, draws, np.random.default_rng(seed))
    present, weights = counts > 0, counts / counts.sum()
    components = variance_components(np.divide(sums, counts, out=np.zeros_like(sums), where=present), present)
    truncated = Components(*(max(c, 0.0) for c in components))
    variance = float(np.dot(components, variance_weights(weights)))
    if variance <= 0.0:
        variance = float(np.dot(truncated, variance_weights(weights)))
    deviations = means - means.mean()
    normal = np.sqrt(variance) / deviations.std() * np.quantile(deviations, [0.025, 0.975])
    widen = t_quantile(0.975, satterthwaite_df(mean_squares(truncated, weights, present))) / Z
    plain = np.quantile(means, [0.025, 0.975])
    return {
        "plain": (float(plain[0]), float(plain[1])),
        "moment_z": (mean + float(normal[0]), mean + float(normal[1])),
        "moment_t": (mean + widen * float(normal[0]), mean + widen * float(normal[1])),
    }


def variance_shares(differences: np.ndarray) -> np.ndarray:
    """The dataset, instance and cell terms of the mean's variance, estimated in one study."""
    sums, counts = cell_totals(differences)
    present = counts > 0
    components = variance_components(np.divide(sums, counts, out=np.zeros_like(sums), where=present), present)
    return np.multiply(components, variance_weights(counts / counts.sum()))


METHODS = ("two_level", "plain", "moment_z", "moment_t", "crossed")


def coverage_row(setting: Setting, studies: int, draws: int, seed: int) -> dict[str, float]:
    """Coverage of each method's 95% interval over ``studies`` simulated studies of ``setting``."""
    truth = true_difference(setting)
    data = simulate_studies(setting, studies, np.random.default_rng(seed))
    covered = dict.fromkeys(METHODS, 0)
    widths, terms, means = [], [], []
    for k, study in enumerate(data):
        intervals = crossed_variants(study, draws, k)
        intervals["two_level"] = two_level_interval(study, min(draws, 400), k)
        result = crossed_interval(study, draws=draws, seed=k)
        intervals["crossed"] = (result.low, result.high)
        for name, (low, high) in intervals.items():
            covered[name] += low <= truth <= high
        widths.append((result.high - result.low, intervals["moment_t"][1] - intervals["moment_t"][0]))
        terms.append(variance_shares(study))
        means.append(result.mean)
    term = np.mean(terms, axis=0)
    width, width_t = np.mean(widths, axis=0)
    return {
        "truth": truth,
        "truth_mc": monte_carlo_difference(setting, 4_000_000, np.random.default_rng(seed + 1)),
        **{name: count / studies for name, count in covered.items()},
        "width": float(width),
        "width_t": float(width_t),
        "sd_mean": float(np.std(means)),
        "mean_error": float(np.mean(means) - truth),
        **dict(zip(("share_dataset", "share_instance", "share_cell"), term / term.sum())),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--studies", type=int, default=1000)
    parser.add_argument("--draws", type=int, default=1000, help="bootstrap draws per study")
    parser.add_argument("--settings", default=",".join(SETTINGS))
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args()
    print(f"{args.studies} studies per setting, {args.draws} bootstrap draws (two-level: {min(args.draws, 400)})")
    columns = ("truth", *METHODS, "width", "width_t", "sd_mean")
    shares = ("share_dataset", "share_instance", "share_cell")
    print(f"{'setting':>10} " + " ".join(f"{c:>9}" for c in columns) + " " + " ".join(f"{c[6:]:>8}" for c in shares))
    for name in args.settings.split(","):
        setting = SETTINGS[name]
        start = time.perf_counter()
        row = coverage_row(setting, args.studies, args.draws, args.seed)
        print(
            f"{name:>10} "
            + " ".join(f"{row[c]:9.4f}" for c in columns)
            + " "
            + " ".join(f"{row[c]:8.2f}" for c in shares)
        )
        print(
            f"{'':>10} {setting.describe()}; truth by Monte Carlo {row['truth_mc']:.4f}, "
            f"mean error {row['mean_error']:+.4f}, {time.perf_counter() - start:.1f} s"
        )


if __name__ == "__main__":
    main()
