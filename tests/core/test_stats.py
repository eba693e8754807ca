"""Confidence intervals against published values."""

import pytest

from gandi.core.stats import wilson_interval


@pytest.mark.parametrize(
    "successes, n, low, high",
    [
        # Wilson 95% intervals (z = 1.96), as tabulated by e.g. Newcombe (1998) and R's prop.test(correct=FALSE)
        (50, 100, 0.4038, 0.5962),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (81, 263, 0.2553, 0.3662),
    ],
)
def test_wilson_interval_matches_known_values(successes, n, low, high):
    lo, hi = wilson_interval(successes, n)
    assert lo == pytest.approx(low, abs=1e-4) and hi == pytest.approx(high, abs=1e-4)


def test_wilson_interval_rejects_bad_counts():
    with pytest.raises(ValueError):
        wilson_interval(5, 0)
    with pytest.raises(ValueError):
        wilson_interval(11, 10)
