"""The paper's toy claims, over 5 fixed seeds, with margins set from measurements.

Setting: n_p = 30 on-target samples from p, n_q = 2000 off-target samples from q, the
default `stable` optimiser preset, 100 epochs for every model (the paper's equal-epoch
protocol). Measured on this machine (seeds 0-4, benchmarks/toy_protocols.py):

    distance_to_p (energy)   gandi [0.128 0.018 0.014 0.022 0.221]  mean 0.080
                             gan_unweighted [0.156 0.157 0.424 0.146 0.150]  mean 0.207
                             gan, equal epochs [0.533 0.143 0.583 0.339 0.862]  mean 0.492
    off_mode_fraction        gandi [0.016 0.040 0.030 0.003 0.128]
                             gan_unweighted [0.341 0.318 0.482 0.324 0.318]

At an equal number of generator steps (6400) a GAN on Dp is level with GANDI in four seeds
and collapses in one (mean 0.174); that comparison is reported by the benchmark, not
asserted here.
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

import pytest

from gandi.main import run

pytestmark = pytest.mark.slow  # the shared five-seed fixture trains for about two minutes

SEEDS = range(5)
QUIET = ["domain=toy_gmm", "train.max_epochs=100", "train.histograms=false", "train.figure_every=1000000",
         "train.checkpoint_every=null"]


@pytest.fixture(scope="module")
def toy_results(request) -> dict[str, list[dict]]:
    from hydra import compose, initialize_config_dir
    from gandi.schema import register_schema

    from conftest import CONF

    logging.disable(logging.INFO)
    out: dict[str, list[dict]] = {}
    register_schema()  # the presets name the schema (gandi/schema.py)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for model in ("gandi", "gan_unweighted", "gan"):
            out[model] = []
            for seed in SEEDS:
                cfg = compose("config", overrides=[f"model={model}", f"seed={seed}", *QUIET])
                with tempfile.TemporaryDirectory() as tmp:
                    out[model].append(run(cfg, Path(tmp)))
    logging.disable(logging.NOTSET)
    return out


def _per_seed(results: dict[str, list[dict]], model: str, key: str) -> list[float]:
    return [r[key] for r in results[model]]


def test_weighting_keeps_samples_out_of_the_mode_p_lacks(toy_results):
    gandi = _per_seed(toy_results, "gandi", "off_mode_fraction")
    pool = _per_seed(toy_results, "gan_unweighted", "off_mode_fraction")
    # measured worst ratio 0.40 (seed 4); the unweighted pool puts ~1/3 of its mass there
    for seed, (g, u) in enumerate(zip(gandi, pool)):
        assert g < 0.5 * u, f"seed {seed}: gandi {g:.3f} vs gan_unweighted {u:.3f}"


def test_weighting_brings_samples_closer_to_p(toy_results):
    gandi = _per_seed(toy_results, "gandi", "distance_to_p")
    pool = _per_seed(toy_results, "gan_unweighted", "distance_to_p")
    # measured means 0.080 vs 0.207 (ratio 0.39)
    assert sum(gandi) < 0.75 * sum(pool), f"gandi {gandi} vs gan_unweighted {pool}"


def test_at_equal_epochs_gandi_beats_a_gan_on_dp_in_every_seed(toy_results):
    gandi = _per_seed(toy_results, "gandi", "distance_to_p")
    gan = _per_seed(toy_results, "gan", "distance_to_p")
    # the paper's protocol; measured worst ratio 0.26 (seed 4). GANDI takes 64 steps an epoch
    # here against the GAN's one: this is largely an update-count effect
    for seed, (g, d) in enumerate(zip(gandi, gan)):
        assert g < 0.5 * d, f"seed {seed}: gandi {g:.3f} vs gan {d:.3f}"
    steps = {m: toy_results[m][0]["training"]["generator_steps"] for m in ("gandi", "gan")}
    assert steps == {"gandi": 6400, "gan": 100}


def test_the_ratio_estimate_is_useful(toy_results):
    errors = _per_seed(toy_results, "gandi", "w_error")
    # w_hat = 0 scores 1.0; measured 0.22-0.39 with early stopping (1.1-2.6 when trained 4000 full-batch steps)
    assert max(errors) < 0.6, errors
