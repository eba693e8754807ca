"""The crossed interval of paired differences: its coverage, its clustering and its missing searches."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import ROOT

from gandi.core.clustered import crossed_interval, variance_components

sys.path.insert(0, str(ROOT / "benchmarks"))
from interval_coverage import SEED, Setting, simulate_studies, true_difference  # noqa: E402


def test_coverage_where_the_dataset_effect_dominates_three_datasets():
    """1,000 simulated studies of the benchmark's ``dataset_d3`` setting; the 95% intervals must
    cover the true mean difference (by integration, not from the studies) 93-97% of the time.

    The most demanding setting of benchmarks/interval_coverage.py: three datasets with a sizeable
    dataset effect (sd 0.6 on the learned logit), so the dataset term (about 80% of the mean's
    variance) is known to two degrees of freedom. There every alternative measured misses the band:
    the plain crossed bootstrap (87%), its moment-corrected form with normal quantiles (88%) and
    with Satterthwaite-t quantiles (92%). 1,000 bootstrap draws per study give the same coverage
    as 4,000 within the Monte Carlo error (docs/statistics.md)."""
    setting = Setting("dataset_d3", 0.5, 1.5, 0.5, 0.6, 0.3, 0.3, datasets=3)
    truth = true_difference(setting)
    studies = simulate_studies(setting, 1000, np.random.default_rng(SEED))
    intervals = np.array([crossed_interval(study, draws=1000, seed=k)[1:3] for k, study in enumerate(studies)])
    coverage = float(np.mean((intervals[:, 0] <= truth) & (truth <= intervals[:, 1])))
    assert 0.93 <= coverage <= 0.97, coverage


def shuffled_instances(differences: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The same searches with the instances permuted independently per (dataset, stream)."""
    out = differences.copy()
    for d in range(differences.shape[0]):
        for r in range(differences.shape[2]):
            out[d, :, r] = differences[d, rng.permutation(differences.shape[1]), r]
    return out


def test_instance_effects_widen_the_interval():
    """Strong instance effects shared by every dataset and stream (the uniform searches the same in
    each dataset) against the same searches with the instances shuffled per dataset and stream: the
    same mean and per-dataset means, but intervals about 1.7 times as wide on average over 20
    studies. Searches resampled as if independent within datasets (the current report's
    two-level bootstrap) give the same width to both, a ratio of 1.0."""
    setting = Setting("instances", -0.5, 2.0, 0.5, 0.2, 1.0, 0.2)
    rng = np.random.default_rng(4)
    widths = []
    for study in simulate_studies(setting, 20, np.random.default_rng(3)):
        a, b = crossed_interval(study, draws=1000), crossed_interval(shuffled_instances(study, rng), draws=1000)
        assert a.mean == pytest.approx(b.mean, abs=1e-12)
        widths.append((a.high - a.low, b.high - b.low))
    clustered, shuffled = np.mean(widths, axis=0)
    assert clustered > 1.3 * shuffled, (clustered, shuffled)


def test_datasets_with_different_instances():
    """Datasets whose instance sets differ (NaN cells) and a few missing streams: a finite interval
    around the plain mean over the searches present."""
    rng = np.random.default_rng(11)
    differences = simulate_studies(Setting("missing", 0.0, 1.5, 0.5, 0.4, 0.5, 0.3, datasets=4), 1, rng)[0]
    for d in range(4):
        differences[d, rng.choice(100, size=10 + 5 * d, replace=False)] = np.nan
    differences[0, :60, 2] = np.nan
    differences[:, 99] = np.nan  # an instance no dataset planned
    result = crossed_interval(differences, draws=1000)
    assert result.mean == pytest.approx(float(np.nanmean(differences)), abs=1e-12)
    assert np.isfinite([result.low, result.high]).all() and result.low < result.mean < result.high


def test_components_on_complete_data_are_the_anova_estimates():
    rng = np.random.default_rng(5)
    means = rng.normal(size=(4, 1)) + rng.normal(size=(1, 30)) + rng.normal(size=(4, 30))
    d, i = means.shape
    grand, rows, columns = means.mean(), means.mean(axis=1), means.mean(axis=0)
    ms_a = i * ((rows - grand) ** 2).sum() / (d - 1)
    ms_b = d * ((columns - grand) ** 2).sum() / (i - 1)
    ms_e = ((means - rows[:, None] - columns[None, :] + grand) ** 2).sum() / ((d - 1) * (i - 1))
    components = variance_components(means, np.ones_like(means, bool))
    expected = ((ms_a - ms_e) / i, (ms_b - ms_e) / d, ms_e)
    assert components == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_the_same_seed_gives_the_same_interval_and_the_method_is_named():
    differences = simulate_studies(Setting("typical", 0.0, 1.5, 0.5, 0.4, 0.5, 0.3), 1, np.random.default_rng(2))[0]
    first, second = crossed_interval(differences, seed=9), crossed_interval(differences, seed=9)
    assert first[:3] == pytest.approx(second[:3], rel=1e-12)
    assert first.method == "crossed_bootstrap_generalized_pivot"


def test_too_little_data():
    one_dataset = np.zeros((3, 5, 2))
    one_dataset[1:] = np.nan
    one_dataset[0, :3] = 1.0
    result = crossed_interval(one_dataset)
    assert result.mean == pytest.approx(0.6) and np.isnan([result.low, result.high]).all()
    constant = np.ones((3, 5, 2))
    assert crossed_interval(constant)[:3] == pytest.approx((1.0, 1.0, 1.0))
    with pytest.raises(ValueError):
        crossed_interval(np.full((2, 3, 1), np.nan))
    with pytest.raises(ValueError):
        crossed_interval(np.zeros((2, 3)))
