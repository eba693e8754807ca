"""The paper's toy claims, over 10 fixed seeds, stated so that they survive floating-point rounding.

Setting: n_p = 30 on-target samples from p, n_q = 2000 off-target samples from q, the default
`stable` optimiser preset, 100 epochs for every model (the paper's equal-epoch protocol). Each
model trains its 10 seeds as one `train.seeds` batch.

Why over a set, not "in every seed": which CPU kernels torch dispatches to (AMX, AVX-512,
AVX2, the default set) changes the rounding, and that alone decides whether some seeds' GANs
collapse. Seed 4's GANDI distance_to_p is 0.221 on an Intel machine with AMX, 0.761 with the
native kernels of an AMD EPYC (AVX2) and 0.067 there under ATEN_CPU_CAPABILITY=default. A
claim about each seed is a claim about one machine.

The rule, written before seeds 10-19 were run (the margins come from seeds 0-4 under the three
kernel sets above; docs/toy_statistics.md has every seed's values per kernel set):

1. weighting keeps samples out of the mode p lacks: GANDI's off_mode_fraction is below half
   of gan_unweighted's in at least 8 of the 10 seeds (seeds 0-4: 15 of 15 seed-kernel pairs);
2. weighting brings samples closer to p: the median of GANDI's distance_to_p is below half of
   gan_unweighted's median (seeds 0-4: 0.02 against 0.15), and GANDI is the closer in at least
   6 of the 10 seeds (13 of 15 pairs);
3. at equal epochs GANDI beats a GAN on Dp: GANDI is the closer to p in at least 7 of the 10
   seeds (15 of 15 pairs), and its median distance is below half of the GAN's (0.02 against
   0.50). GANDI takes 64 generator steps an epoch against the GAN's one, so this is largely an
   update-count effect; at equal steps the two are level (benchmarks/toy_protocols.py reports
   it, nothing here asserts it);
4. the ratio estimate is useful (w_hat = 0 scores 1.0): the median w_error is below 0.5 and
   w_error is below 0.75 in at least 9 of the 10 seeds (seeds 0-4: 0.22-0.57, median 0.30).

Each rule is a function below, and the tests that are not marked slow check that each one
rejects the data it must reject (GANDI's values swapped with its baseline's).
"""

from __future__ import annotations

import logging
import statistics
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pytest

from gandi.run.job import run

SEEDS = list(range(10, 20))
MODELS = ("gandi", "gan_unweighted", "gan")
QUIET = [
    "domain=toy_gmm",
    "train.max_epochs=100",
    "train.histograms=false",
    "train.figure_every=1000000",
    "train.checkpoint_every=null",
]


def seeds_below(values: Sequence[float], bounds: Sequence[float], factor: float = 1.0) -> int:
    """In how many seeds ``values[i] < factor * bounds[i]``."""
    return sum(v < factor * b for v, b in zip(values, bounds))


def keeps_out_of_the_missing_mode(gandi_off: Sequence[float], pool_off: Sequence[float]) -> bool:
    """Rule 1 on off_mode_fraction per seed."""
    return seeds_below(gandi_off, pool_off, 0.5) >= 8


def closer_to_p_than_the_pool(gandi: Sequence[float], pool: Sequence[float]) -> bool:
    """Rule 2 on distance_to_p per seed."""
    return statistics.median(gandi) < 0.5 * statistics.median(pool) and seeds_below(gandi, pool) >= 6


def beats_a_gan_on_dp(gandi: Sequence[float], gan: Sequence[float]) -> bool:
    """Rule 3 on distance_to_p per seed."""
    return seeds_below(gandi, gan) >= 7 and statistics.median(gandi) < 0.5 * statistics.median(gan)


def ratio_is_useful(w_error: Sequence[float]) -> bool:
    """Rule 4 on the ratio net's normalised error per seed."""
    return statistics.median(w_error) < 0.5 and sum(e < 0.75 for e in w_error) >= 9


@pytest.fixture(scope="module")
def toy_results() -> dict[str, list[dict]]:
    from conftest import CONF
    from hydra import compose, initialize_config_dir

    from gandi.config.schema import register_schema

    logging.disable(logging.INFO)
    out: dict[str, list[dict]] = {}
    register_schema()  # the presets name the schema (gandi/config/schema.py)
    seeds = ",".join(map(str, SEEDS))
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for model in MODELS:
            cfg = compose("config", overrides=[f"model={model}", f"train.seeds=[{seeds}]", *QUIET])
            with tempfile.TemporaryDirectory() as tmp:
                by_seed = run(cfg, Path(tmp))["seeds"]
            out[model] = [by_seed[s] for s in SEEDS]
    logging.disable(logging.NOTSET)
    return out


def _per_seed(results: dict[str, list[dict]], model: str, key: str) -> list[float]:
    return [r[key] for r in results[model]]


@pytest.mark.slow  # the shared fixture trains 3 x 10 seeds, about two minutes
def test_weighting_keeps_samples_out_of_the_mode_p_lacks(toy_results):
    gandi = _per_seed(toy_results, "gandi", "off_mode_fraction")
    pool = _per_seed(toy_results, "gan_unweighted", "off_mode_fraction")
    assert keeps_out_of_the_missing_mode(gandi, pool), f"gandi {gandi} vs gan_unweighted {pool}"


@pytest.mark.slow
def test_weighting_brings_samples_closer_to_p(toy_results):
    gandi = _per_seed(toy_results, "gandi", "distance_to_p")
    pool = _per_seed(toy_results, "gan_unweighted", "distance_to_p")
    assert closer_to_p_than_the_pool(gandi, pool), f"gandi {gandi} vs gan_unweighted {pool}"


@pytest.mark.slow
def test_at_equal_epochs_gandi_beats_a_gan_on_dp_in_most_seeds(toy_results):
    gandi = _per_seed(toy_results, "gandi", "distance_to_p")
    gan = _per_seed(toy_results, "gan", "distance_to_p")
    assert beats_a_gan_on_dp(gandi, gan), f"gandi {gandi} vs gan {gan}"
    steps = {m: toy_results[m][0]["training"]["generator_steps"] for m in ("gandi", "gan")}
    assert steps == {"gandi": 6400, "gan": 100}


@pytest.mark.slow
def test_the_ratio_estimate_is_useful(toy_results):
    errors = _per_seed(toy_results, "gandi", "w_error")
    assert ratio_is_useful(errors), errors


# seeds 0-4 with the native kernels of an AMD EPYC (AVX2): the rules' own calibration data
CALIBRATION = {
    "gandi": {"off": [0.016, 0.041, 0.039, 0.007, 0.0], "d": [0.121, 0.015, 0.009, 0.024, 0.761]},
    "gan_unweighted": {"off": [0.323, 0.309, 0.512, 0.324, 0.318], "d": [0.145, 0.145, 0.456, 0.146, 0.154]},
    "gan": {"d": [0.543, 0.179, 0.500, 0.320, 0.814]},
}


def _ten(values: list[float]) -> list[float]:
    return values + values  # the rules count out of 10 seeds


def test_each_rule_rejects_the_baseline_in_gandis_place():
    gandi, pool, gan = CALIBRATION["gandi"], CALIBRATION["gan_unweighted"], CALIBRATION["gan"]
    assert keeps_out_of_the_missing_mode(_ten(gandi["off"]), _ten(pool["off"]))
    assert not keeps_out_of_the_missing_mode(_ten(pool["off"]), _ten(gandi["off"]))
    assert closer_to_p_than_the_pool(_ten(gandi["d"]), _ten(pool["d"]))
    assert not closer_to_p_than_the_pool(_ten(pool["d"]), _ten(gandi["d"]))
    assert beats_a_gan_on_dp(_ten(gandi["d"]), _ten(gan["d"]))
    assert not beats_a_gan_on_dp(_ten(gan["d"]), _ten(gandi["d"]))


def test_the_ratio_rule_rejects_an_estimate_no_better_than_zero():
    assert ratio_is_useful([0.39, 0.27, 0.30, 0.22, 0.32] * 2)
    assert not ratio_is_useful([1.0] * 10)  # what w_hat = 0 scores
    assert not ratio_is_useful([0.3] * 8 + [0.9, 0.9])  # two seeds without a useful ratio
