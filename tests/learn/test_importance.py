"""LSIF ratio estimation against known ratios, and the bootstrap's frequencies."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gandi.core.errors import ConfigError
from gandi.evaluate.metrics import ratio_nmse
from gandi.learn.options import ArchSettings, RatioSettings
from gandi.learn.ratio.importance import bootstrap_indices, fit_ratio, lsif_loss, normalise_by_group
from gandi.learn.training.callbacks import EarlyStopping
from gandi.learn.training.trainer import ShuffledBatches, Trainer, TrainModule
from gandi_tasks.toy_gmm import GaussianMixture, ToyGMM

ARCH = ArchSettings("dense", noise_dim=4, d_hidden=(64, 64), g_hidden=(64, 64), w_hidden=(64, 64))
# patience 100 (the default is 200): the fits below stop 1-4 times as early, and each assertion's
# margin was measured under it over 6 seeds (its comment)
FIT = RatioSettings(max_epochs=3000, patience=100)


def _no_context(x: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.as_tensor(x, dtype=torch.float32), torch.zeros(len(x), 0)


def _fit(p_samples: np.ndarray, q_samples: np.ndarray, seed: int = 0):
    spec = ARCH.ratio(p_samples.shape[1], (0,))
    module, _ = fit_ratio(spec, _no_context(p_samples), _no_context(q_samples), FIT, seed=seed)
    return lambda x: module.weights(*_no_context(x)).numpy()


def test_lsif_minimiser_is_the_ratio():
    # mean form: for a constant w_hat = c with p = q, J(c) = c^2/2 - c is smallest at c = 1
    ones = torch.ones(100, 1)
    values = {c: float(lsif_loss(c * ones, c * ones)) for c in (0.5, 1.0, 1.5)}
    assert min(values, key=values.get) == 1.0


def test_lsif_recovers_an_analytic_gaussian_ratio():
    # p = N(0, 0.5^2), q = N(0, 1): w(x) = 2 exp(-1.5 x^2)
    rng = np.random.default_rng(0)
    p, q, held = 0.5 * rng.standard_normal((2000, 1)), rng.standard_normal((2000, 1)), rng.standard_normal((5000, 1))
    w_hat = _fit(p, q)(held)
    w = 2.0 * np.exp(-1.5 * held[:, 0] ** 2)
    # measured 0.005-0.015 over 6 seeds (0.014 here, in 446 epochs; patience 200: 0.009 in 1792);
    # an estimate that ignores x (w_hat = 1) scores 0.34
    assert ratio_nmse(w_hat, w) < 0.05


def test_ratio_is_one_when_p_equals_q():
    rng = np.random.default_rng(1)
    p, q, held = (rng.standard_normal((2000, 2)) for _ in range(3))
    w_hat = _fit(p, q)(held)
    # measured over 6 seeds: |mean w_hat - 1| 0.001-0.036, mean |w_hat - 1| 0.059-0.104
    assert abs(w_hat.mean() - 1.0) < 0.1
    assert np.mean(np.abs(w_hat - 1.0)) < 0.15


def test_log_ratio_is_higher_on_p_than_on_q():
    toy = ToyGMM(
        GaussianMixture.from_config({"means": [[1, 1], [3, 1]], "stds": [0.2, 0.2], "weights": [1, 1]}, "p"),
        GaussianMixture.from_config({"means": [[1, 1], [3, 1], [2, 2]], "stds": [0.4] * 3, "weights": [1] * 3}, "q"),
        n_p=100,
        n_q=2000,
        action_low=[-0.5, -0.5],
        action_high=[4.5, 3.5],
    )
    on, off = toy.sample_experience(np.random.default_rng(2))
    w_hat = _fit(on, off)
    rng = np.random.default_rng(3)
    log_w = lambda x: np.log(np.maximum(w_hat(x), 1e-6)).mean()  # noqa: E731
    # true mean log w: ~1.2 on p, ~-1.5 on q; require a clear gap (measured 1.8-6.8 over 6 seeds, 2.9 here)
    assert log_w(toy.p.sample(2000, rng)) > log_w(toy.q.sample(2000, rng)) + 1.0


def _chi_square(counts: np.ndarray, probs: np.ndarray) -> float:
    expected = probs * counts.sum()
    return float(((counts - expected) ** 2 / expected).sum())


def test_bootstrap_frequencies_match_normalised_weights():
    weights = np.array([0.0, 0.5, 1.0, 2.0, 4.0, -1.0, 0.25, 3.0, 1.5, 0.75])  # a negative one counts as 0
    idx = bootstrap_indices(weights, np.random.default_rng(7), size=200_000)
    counts = np.bincount(idx, minlength=len(weights))
    assert counts[0] == 0 and counts[5] == 0
    keep = weights > 0
    probs = weights[keep] / weights[keep].sum()
    # 7 categories -> df = 6; the 0.999 quantile of chi-square(6) is 22.46
    assert _chi_square(counts[keep], probs) < 22.46
    # the same draw is far from the unweighted distribution: the test has power
    assert _chi_square(counts[keep], np.full(keep.sum(), 1 / keep.sum())) > 1000


def test_bootstrap_defaults_to_the_pool_size_and_is_seeded():
    w = np.random.default_rng(0).random(50)
    a = bootstrap_indices(w, np.random.default_rng(5))
    assert len(a) == 50
    np.testing.assert_array_equal(a, bootstrap_indices(w, np.random.default_rng(5)))


def test_bootstrap_refuses_all_zero_weights():
    with pytest.raises(ValueError, match="every importance weight is zero"):
        bootstrap_indices(np.array([0.0, -1.0]), np.random.default_rng(0))


class Diverging(TrainModule):
    """A scalar that walks down by one per step; its held-out metric turns NaN at step 4."""

    def __init__(self) -> None:
        super().__init__()
        self.x = torch.nn.Parameter(torch.zeros(()))

    def configure_optimizers(self):
        return {"x": torch.optim.SGD([self.x], lr=1.0)}

    def training_step(self, batch, optimizers):
        with torch.no_grad():
            self.x -= 1.0
        return {"loss": self.x.detach().clone()}

    def validation_step(self, batch):
        return {"loss": self.x.item() if self.x.item() > -4 else float("nan")}


def test_early_stopping_stops_at_a_non_finite_metric_and_restores_the_best_weights():
    # LSIF is unbounded below when the off-target set is tiny (stow), and a fit can diverge
    stopper, module = EarlyStopping("val/loss", patience=1000), Diverging()
    result = Trainer(max_epochs=100, callbacks=[stopper]).fit(module, ShuffledBatches((torch.zeros(1),), 1), val=())
    assert stopper.stopped_non_finite and result.epochs == 4
    assert (stopper.best, stopper.best_epoch, module.x.item()) == (-3.0, 3, -3.0)


def test_effective_sample_size_of_equal_and_concentrated_weights():
    from gandi.learn.ratio.importance import effective_sample_size

    assert effective_sample_size(np.ones(50)) == pytest.approx(50.0)
    assert effective_sample_size(np.array([0.0, 0.0, 7.0, -1.0])) == pytest.approx(1.0)  # negatives clip to 0
    assert effective_sample_size(np.array([1.0, 1.0, 2.0])) == pytest.approx(16 / 6)


def test_rulsif_recovers_the_relative_ratio_and_is_bounded():
    # p = N(0, 0.5^2), q = N(0, 1): w = 2 exp(-1.5 x^2) peaks at 2; with alpha = 0.5 the
    # relative ratio w / (alpha w + 1 - alpha) peaks at 4/3 and can never exceed 1/alpha = 2
    rng = np.random.default_rng(0)
    p, q, held = 0.5 * rng.standard_normal((2000, 1)), rng.standard_normal((2000, 1)), rng.standard_normal((5000, 1))
    spec = ARCH.ratio(1, (0,))
    module, _ = fit_ratio(
        spec, _no_context(p), _no_context(q), RatioSettings(max_epochs=3000, patience=100, alpha=0.5), seed=0
    )
    w_hat = module.weights(*_no_context(held)).numpy()
    w = 2.0 * np.exp(-1.5 * held[:, 0] ** 2)
    relative = w / (0.5 * w + 0.5)
    # measured over 6 seeds: 0.0015-0.017 against the relative ratio, 5.7-53 times less than against p/q
    assert ratio_nmse(w_hat, relative) < 0.05
    assert ratio_nmse(w_hat, w) > 4 * ratio_nmse(w_hat, relative)  # it fits the relative ratio, not p/q


def _unsupported_bootstrap(alpha: float, seed: int):
    """GANDI's bootstrap where q lacks the right half of p's support (p/q is unbounded there)."""
    import tempfile
    from pathlib import Path

    from gandi.learn.options import OptimSettings
    from gandi.learn.settings import LearnSettings, TrainSettings
    from gandi.learn.training_data import TargetInputs, bootstrap

    rng = np.random.default_rng(seed)
    on = np.clip(rng.normal(0.45, 0.2, (30, 1)), -1, 1)  # about 60% of p's mass lies beyond 0.4
    off = rng.uniform(-1.0, 0.4, (400, 1))
    settings = LearnSettings(
        "gandi",
        ARCH,
        OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None),
        TrainSettings(seed=seed),
        RatioSettings(alpha=alpha),
    )
    with tempfile.TemporaryDirectory() as tmp:
        inputs = TargetInputs(settings, _no_context(on), _no_context(off), Path(tmp), None)
        bootstrap(inputs)
    return inputs.info


@pytest.mark.parametrize("seed", [0, 3])  # seeds 1 and 2: the same, their plain fits 3-6 times as long
def test_a_bounded_ratio_keeps_the_bootstrap_broad_where_the_plain_one_collapses(seed, caplog):
    with caplog.at_level("WARNING", logger="gandi.learn.training_data"):
        plain = _unsupported_bootstrap(0.0, seed)
    assert plain["w_hat_ess_low"] and "min_ess_share" in caplog.text  # the warning fires
    caplog.clear()
    with caplog.at_level("WARNING", logger="gandi.learn.training_data"):
        bounded = _unsupported_bootstrap(0.1, seed)
    assert not bounded["w_hat_ess_low"] and "min_ess_share" not in caplog.text
    # measured over seeds 0-3: 16-19 unique of the 430 pool actions (ESS 2-3%) with alpha = 0,
    # 84-156 (ESS 11-26%) with alpha = 0.1
    assert bounded["bootstrap_unique"] >= 0.15 * 430
    assert bounded["bootstrap_unique"] > 4 * plain["bootstrap_unique"]


def test_an_omega_conditioned_ratio_ignores_the_rest_of_the_context(tmp_path):
    """With model.importance.context=omega the ratio sees (action, omega); the GAN's data keeps
    the full context. Here the full context would give the on-target rows away (a flag column)."""
    from gandi.learn.fitting import train_sampler
    from gandi.learn.options import OptimSettings
    from gandi.learn.settings import LearnSettings, TrainSettings
    from gandi.plan.data import ActionScaler, LabelledActions

    rng = np.random.default_rng(0)
    n_on, n_off = 60, 300
    on, off = rng.uniform(-0.5, 0.5, (n_on, 1)), rng.uniform(-1, 1, (n_off, 1))
    omega_on, omega_off = np.ones((n_on, 1)), np.ones((n_off, 1))
    flag_on, flag_off = np.column_stack([omega_on, np.ones(n_on)]), np.column_stack([omega_off, np.zeros(n_off)])
    data = LabelledActions(on, flag_on, off, flag_off, omega_on, omega_off)
    shares = {}
    for context in ("all", "omega"):
        settings = LearnSettings(
            "gandi",
            ARCH,
            OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None),
            TrainSettings(max_epochs=1),
            RatioSettings(max_epochs=2000, patience=100, context=context),
        )
        trained = train_sampler(
            settings, data, ActionScaler(np.array([-1.0]), np.array([1.0])), tmp_path / context, None
        )
        assert trained.ratio.net.spec.context_shape == ((2,) if context == "all" else (1,))
        shares[context] = trained.info["w_hat_ess_share"]
    # measured: ESS 16.7% (= 60/360: all weight on the on-target rows) with the flag, 56.6% without
    # (data seeds 0-2: 16.7% and 56.6-75.3%);
    # the flag lets the full-context ratio put all weight on the on-target rows (ESS ~ n_on / pool);
    # on omega alone it can only weigh actions, and |a| < 0.5 covers half the off-target rows too
    assert shares["all"] < 0.25 < shares["omega"]


def test_an_omega_conditioned_ratio_needs_omegas():
    from gandi.core.errors import ConfigError
    from gandi.learn.options import OptimSettings
    from gandi.learn.settings import LearnSettings
    from gandi.learn.training_data import TargetInputs

    settings = LearnSettings(
        "gandi",
        ARCH,
        OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), None),
        importance=RatioSettings(context="omega"),
    )
    inputs = TargetInputs(settings, _no_context(np.zeros((3, 1))), _no_context(np.zeros((3, 1))), None, None)
    with pytest.raises(ConfigError, match=r"model\.importance\.context: omega needs"):
        inputs.ratio_inputs()


def test_node_normalisation_divides_each_weight_by_its_nodes_mean():
    w = np.array([2.0, 6.0, 1.0, 0.0, 0.0, -1.0])
    nodes = np.array([0, 0, 1, 2, 2, 1])
    out = normalise_by_group(w, nodes)
    # node 0: mean 4; node 1: mean of (1, 0 after clipping) 0.5; node 2: all zero stays zero
    assert out.tolist() == [0.5, 1.5, 2.0, 0.0, 0.0, 0.0]


def test_an_unknown_normalisation_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"model\.importance\.normalise: must be null or 'node' \(got 'state'\)"):
        RatioSettings(normalise="state")


def test_a_node_cap_bounds_each_nodes_mean_and_leaves_nodes_below_it_alone():
    w = np.array([2.0, 6.0, 1.0, 0.0, 0.0, -1.0])
    nodes = np.array([0, 0, 1, 2, 2, 1])
    # node 0: mean 4 capped at 2, so its weights halve; node 1: mean 0.5 below the cap, kept
    assert normalise_by_group(w, nodes, cap=2.0).tolist() == [1.0, 3.0, 1.0, 0.0, 0.0, 0.0]
    assert normalise_by_group(w, nodes, cap=1e9).tolist() == [2.0, 6.0, 1.0, 0.0, 0.0, 0.0]  # the joint ratio


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"node_cap": 0.0}, r"node_cap: must be a finite number > 0 or null \(got 0\.0\)"),
        ({"node_cap": float("nan")}, r"node_cap: must be a finite number > 0 or null \(got nan\)"),
        ({"node_cap": 2.0, "normalise": None}, r"node_cap: .*needs model\.importance\.normalise=node"),
    ],
)
def test_a_bad_node_cap_is_refused_naming_the_key(bad, match):
    with pytest.raises(ConfigError, match=r"model\.importance\." + match):
        RatioSettings(**{"normalise": "node", **bad})
