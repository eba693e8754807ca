"""The normalizing flow sampler (gandi.learn.generators.flow): it learns a conditional two-mode mixture by
(weighted) maximum likelihood, its density is one on the action box, its samples stay inside the
box and are reproducible from numpy, and it reloads from an epoch checkpoint."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gandi.core.errors import CheckpointError
from gandi.learn.generators.flow import BoxFlow, FlowModule, FlowSampler, FlowSpec, flow_module
from gandi.learn.options import ArchSettings, FamilySettings, OptimSettings
from gandi.learn.settings import LearnSettings, TrainSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, TRAINER_FORMAT, load_checkpoint, save_checkpoint
from gandi.learn.training.trainer import Callback, ShuffledBatches, Trainer
from gandi.plan.data import ActionScaler, ContextScaler, scalers_to_meta

FAST = OptimSettings("fast", 1e-3, 1e-2, (0.9, 0.999), None)
ARCH = ArchSettings("dense", noise_dim=2, d_hidden=(8,), g_hidden=(8,), w_hidden=(8,))


def _module(seed: int = 0, action_dim: int = 2, context_shape: tuple[int, ...] = (1,), **spec) -> FlowModule:
    torch.manual_seed(seed)  # initial weights, as the pipeline seeds before building a module
    hidden = spec.pop("hidden", (32, 32))
    return FlowModule(FlowSpec(action_dim, context_shape, hidden=hidden, **spec), FAST, noise_seed=100 + seed)


def _mixture(n: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Two modes per context: at +-(0.5, 0.5) for c = 0, at +-(0.5, -0.5) for c = 1, std 0.1."""
    g = torch.Generator().manual_seed(seed)
    c = (torch.rand(n, 1, generator=g) < 0.5).float()
    side = torch.where(torch.rand(n, 1, generator=g) < 0.5, -1.0, 1.0)
    centre = torch.cat([0.5 * side, 0.5 * side * (1 - 2 * c)], dim=1)
    return (centre + 0.1 * torch.randn(n, 2, generator=g)).clamp(-1, 1), c


def _fit(module: FlowModule, *rows: torch.Tensor, epochs: int = 20) -> FlowModule:
    Trainer(max_epochs=epochs, seed=1).fit(module, ShuffledBatches(rows, batch_size=100))
    return module


def _draws(module: FlowModule, context: float, n: int = 4000) -> np.ndarray:
    return module.sample(torch.full((n, 1), context), torch.Generator().manual_seed(0)).numpy()


def _recovers_modes(samples: np.ndarray, context: float) -> bool:
    """Nearly all samples in the context's two quadrants, about half in each, each mode's mean near its centre."""
    sign = 1.0 - 2.0 * context
    right = samples[:, 0] > 0
    in_quadrants = np.mean(np.sign(samples[:, 0]) * np.sign(samples[:, 1]) == sign)
    means = [samples[right].mean(axis=0), samples[~right].mean(axis=0)] if 0 < right.sum() < len(samples) else []
    centres = [np.array([0.5, 0.5 * sign]), np.array([-0.5, -0.5 * sign])]
    return (
        in_quadrants > 0.95
        and 0.35 < right.mean() < 0.65
        and len(means) == 2
        and all(np.abs(m - c).max() < 0.1 for m, c in zip(means, centres))
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_each_contexts_modes(seed):
    x, c = _mixture(1000, seed)
    assert not _recovers_modes(_draws(_module(seed), 0.0), 0.0)  # the check can fail
    module = _fit(_module(seed), x, c)
    for context in (0.0, 1.0):
        assert _recovers_modes(_draws(module, context), context), (seed, context)


def test_weighted_loss_equals_duplicated_rows():
    x, c = _mixture(200, 3)
    w = torch.where(x[:, 0] > 0, 2.0, 1.0)
    doubled = x[:, 0] > 0
    xd, cd = torch.cat([x, x[doubled]]), torch.cat([c, c[doubled]])
    module = _module(3)
    frozen = {"flow": torch.optim.SGD(module.parameters(), lr=0.0)}  # the step leaves the weights as they are
    weighted, duplicated = module.training_step((x, c, w), frozen), module.training_step((xd, cd), frozen)
    assert abs(float(weighted["loss"]) - float(duplicated["loss"])) < 1e-4
    val_w, val_d = module.validation_step((x, c, w)), module.validation_step((xd, cd))
    assert abs(val_w["heldout_nll"] - val_d["heldout_nll"]) < 1e-4
    assert abs(val_w["heldout_nll"] - module.validation_step((x, c))["heldout_nll"]) > 1e-3  # weights matter


def test_zero_weights_remove_a_mode():
    x, c = _mixture(1000, 4)
    w = (x[:, 0] > 0).float()  # the left mode of each context counts for nothing
    module = _fit(_module(4), x, c, w)
    for context in (0.0, 1.0):
        samples = _draws(module, context)
        assert np.mean(samples[:, 0] < 0) < 0.05, context


def test_a_batch_without_weight_moves_nothing_and_a_weightless_held_out_set_is_read_unweighted():
    """The pool's rows w_hat gives no weight: a batch of only those once made the weighted loss
    0 / 0, NaN, and every weight after it (docs/final.md, round 2, claim 7)."""
    x, c = _mixture(64, 3)
    module = _module(3)
    before = [p.detach().clone() for p in module.parameters()]
    sgd = {"flow": torch.optim.SGD(module.parameters(), lr=0.1)}
    out = module.training_step((x, c, torch.zeros(len(x))), sgd)
    assert float(out["loss"]) == 0.0 and np.isfinite(float(out["nll"]))
    assert all(torch.equal(a, b) for a, b in zip(before, module.parameters()))
    held_out = module.validation_step((x, c, torch.zeros(len(x))))["heldout_nll"]
    assert held_out == pytest.approx(module.validation_step((x, c))["heldout_nll"], abs=1e-6)


def _grid(n: int, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, float]:
    """Midpoints of an n^d grid over the box and the volume of one cell."""
    axes = [lo + (np.arange(n) + 0.5) * (hi - lo) / n for lo, hi in zip(low, high)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(low))
    return points, float(np.prod((high - low) / n))


@pytest.mark.parametrize("kind", ["nsf", "maf"])
def test_density_integrates_to_one_over_the_action_box(kind):
    x, c = _mixture(1000, 5)
    module = _fit(_module(5, kind=kind), x, c, epochs=5)
    scaler = ActionScaler(np.array([0.0, -2.0]), np.array([1.0, 4.0]))
    sampler = module.planning_sampler(scaler, ContextScaler(np.array([0.5]), np.array([0.5])))
    points, cell = _grid(300, scaler.low, scaler.high)
    for raw_context in (0.0, 1.0):  # the context scaler maps these to -1 and 1
        density = np.exp(sampler.log_prob(points, np.full((len(points), 1), raw_context)))
        assert abs(density.sum() * cell - 1.0) < 0.03, (kind, raw_context)
    outside = sampler.log_prob(np.array([[1.5, 0.0], [0.5, -2.5]]), np.zeros((2, 1)))
    assert np.all(outside == -np.inf)


def test_density_without_context_in_one_dimension():
    module = _module(6, action_dim=1, context_shape=(0,))
    x = (0.3 + 0.25 * torch.randn(500, 1, generator=torch.Generator().manual_seed(6))).clamp(-1, 1)
    _fit(module, x, torch.zeros(500, 0), epochs=60)
    sampler = module.planning_sampler(ActionScaler(np.array([-3.0]), np.array([3.0])))
    points, cell = _grid(4000, sampler.scaler.low, sampler.scaler.high)
    assert abs(np.exp(sampler.log_prob(points, np.zeros((len(points), 0)))).sum() * cell - 1.0) < 0.02
    draws = sampler.sample(np.zeros(0), 5000, np.random.default_rng(0)) / 3.0
    # loose margins: a flow without context learns its splines' own parameters, more slowly than
    # a conditioner's outputs
    assert abs(draws.mean() - 0.3) < 0.1 and abs(draws.std() - 0.25) < 0.1, (draws.mean(), draws.std())


def test_samples_stay_inside_the_box():
    flow = _module(7).flow
    z = torch.tensor([[50.0, -50.0], [1e4, 1e4], [-1e4, 3.0], [0.0, 0.0]])
    x = flow.inverse(z, torch.zeros(4, 1))
    assert torch.isfinite(x).all() and (x.abs() <= 1.0).all()
    # rows on the box's faces have a finite density and train
    faces = torch.tensor([[1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])
    assert torch.isfinite(flow.log_prob(faces, torch.zeros(3, 1))).all()
    x_data, c = _mixture(1000, 7)
    x_data[:100] = torch.sign(x_data[:100])  # a tenth of the rows at the corners
    module = _fit(_module(7), x_data, c, epochs=3)
    scaler = ActionScaler(np.array([-1.0, 10.0]), np.array([2.0, 11.0]))
    draws = module.planning_sampler(scaler).sample_batch(
        np.repeat([[0.0], [1.0]], 5000, axis=0), np.random.default_rng(1)
    )
    assert np.isfinite(draws).all() and np.all(draws >= scaler.low) and np.all(draws <= scaler.high)


def test_sampling_is_reproducible_from_numpy_and_leaves_torchs_rng_alone():
    sampler = _module(8).planning_sampler(ActionScaler(np.zeros(2), np.ones(2)), ContextScaler.fit(np.eye(2)[:, :1]))
    contexts = np.array([[0.0], [1.0], [1.0]])
    before = torch.get_rng_state()
    first = sampler.sample_batch(contexts, np.random.default_rng(11))
    torch.manual_seed(123)  # torch's state does not enter the draws
    again = sampler.sample_batch(contexts, np.random.default_rng(11))
    torch.set_rng_state(before)
    other = sampler.sample_batch(contexts, np.random.default_rng(12))
    assert torch.equal(torch.get_rng_state(), before)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    one = sampler.sample(np.array([1.0]), 4, np.random.default_rng(3))
    assert one.shape == (4, 2) and np.array_equal(one, sampler.sample(np.array([1.0]), 4, np.random.default_rng(3)))
    with pytest.raises(ValueError, match="context has shape"):
        sampler.sample(np.zeros(2), 4, np.random.default_rng(3))
    assert sampler.sample_batch(np.zeros((0, 1)), np.random.default_rng(3)).shape == (0, 2)
    assert sampler.log_prob(np.zeros((0, 2)), np.zeros((0, 1))).shape == (0,)


def test_contexts_of_several_dimensions_are_flattened():
    module = _module(12, context_shape=(2, 3))
    contexts = torch.randn(7, 2, 3, generator=torch.Generator().manual_seed(12))
    assert module.sample(contexts).shape == (7, 2) and module.nll(torch.zeros(7, 2), contexts).shape == (7,)


class _Metrics(Callback):
    def __init__(self) -> None:
        self.history: list[dict[str, float]] = []

    def on_epoch_end(self, trainer, module, metrics):
        self.history.append(dict(metrics))


def test_checkpoint_round_trip_and_heldout_nll(tmp_path):
    x, c = _mixture(600, 9)
    w = torch.rand(600, generator=torch.Generator().manual_seed(9)) + 0.5
    scaler, context_scaler = ActionScaler(np.array([0.0, -1.0]), np.array([2.0, 1.0])), ContextScaler.fit(c.numpy())
    metrics = _Metrics()
    checkpoints = ModelCheckpoint(tmp_path, meta=scalers_to_meta(scaler, context_scaler))
    module = _module(9)
    Trainer(max_epochs=6, seed=2, callbacks=[checkpoints, metrics]).fit(
        module, ShuffledBatches((x[:500], c[:500], w[:500]), 100), val=(x[500:], c[500:], w[500:])
    )
    held_out = [m["val/heldout_nll"] for m in metrics.history]
    assert all(np.isfinite(held_out)) and held_out[-1] < held_out[0] - 0.3, held_out
    assert {"train/loss", "train/nll"} <= set(metrics.history[0])

    loaded = FlowSampler.from_checkpoint(tmp_path / "epoch_006.pt")
    assert loaded.source == tmp_path / "epoch_006.pt" and loaded.feasibility is None
    assert loaded.context_shape == (1,) and loaded.spec == module.spec
    live = module.planning_sampler(scaler, context_scaler)
    contexts = np.repeat([[0.0], [1.0]], 50, axis=0)
    np.testing.assert_allclose(
        loaded.sample_batch(contexts, np.random.default_rng(5)), live.sample_batch(contexts, np.random.default_rng(5))
    )
    actions = live.sample_batch(contexts, np.random.default_rng(6))
    np.testing.assert_allclose(loaded.log_prob(actions, contexts), live.log_prob(actions, contexts), rtol=1e-6)


def test_mismatched_checkpoints_raise_naming_the_file(tmp_path):
    meta = scalers_to_meta(ActionScaler(np.zeros(2), np.ones(2)), ContextScaler(np.zeros(1), np.ones(1)))
    gan_like = tmp_path / "gan.pt"
    save_checkpoint(gan_like, {"epoch": 1, "global_step": 1, "meta": meta, "generator": {}}, GENERATOR_FORMAT)
    with pytest.raises(CheckpointError, match="gan.pt"):
        FlowSampler.from_checkpoint(gan_like)
    weights = _module(0).export_weights()
    resized = tmp_path / "resized.pt"
    spec = FlowSpec.from_dict({**weights["flow_spec"], "hidden": [16]})
    save_checkpoint(resized, {"meta": meta, **weights, "flow_spec": spec.to_dict()}, GENERATOR_FORMAT)
    with pytest.raises(CheckpointError, match="resized.pt"):
        FlowSampler.from_checkpoint(resized)
    wrong_box = tmp_path / "wrong_box.pt"
    box = scalers_to_meta(ActionScaler(np.zeros(3), np.ones(3)), ContextScaler(np.zeros(1), np.ones(1)))
    save_checkpoint(wrong_box, {"meta": box, **weights}, GENERATOR_FORMAT)
    with pytest.raises(CheckpointError, match="wrong_box.pt"):
        FlowSampler.from_checkpoint(wrong_box)


def test_spec_round_trips_and_refuses_bad_values():
    spec = FlowSpec(3, (2, 4), transforms=2, hidden=(16, 8), kind="maf", bins=6)
    assert FlowSpec.from_dict(spec.to_dict()) == spec and spec.context_dim == 8
    assert isinstance(BoxFlow(spec), torch.nn.Module)
    for bad in ({"kind": "realnvp"}, {"transforms": 0}, {"hidden": (0,)}, {"eps": 0.0}):
        with pytest.raises(ValueError):
            FlowSpec(2, (1,), **bad)


def test_builder_reads_the_models_flow_sizes():
    settings = LearnSettings("flow", ARCH, FAST, TrainSettings(seed=4))
    module = flow_module(settings, 2, (3,))
    assert module.spec == FlowSpec(2, (3,)) and set(module.random_generators()) == {"noise"}
    assert set(module.configure_optimizers()) == {"flow"}
    sized = LearnSettings("flow", ARCH, FAST, options=FamilySettings(flow_transforms=2, flow_hidden=(16,)))
    assert flow_module(sized, 2, (3,)).spec == FlowSpec(2, (3,), transforms=2, hidden=(16,))
    # the module's own noise: sample() without a generator is seeded by train.seed, not torch's state
    torch.manual_seed(0)
    first = flow_module(settings, 2, (3,))
    torch.manual_seed(0)
    second = flow_module(settings, 2, (3,))
    torch.manual_seed(99)
    torch.testing.assert_close(first.sample(torch.zeros(5, 3)), second.sample(torch.zeros(5, 3)))


def _fit_to(directory, epochs: int) -> None:
    x, c = _mixture(200, 10)
    trainer = Trainer(max_epochs=epochs, seed=3, callbacks=[ModelCheckpoint(directory)])
    trainer.fit(_module(10), ShuffledBatches((x, c), batch_size=50), resume_from=directory / "last.pt")


def test_resume_equals_an_uninterrupted_run(tmp_path):
    _fit_to(tmp_path / "straight", 4)
    _fit_to(tmp_path / "resumed", 2)
    _fit_to(tmp_path / "resumed", 4)
    last = load_checkpoint(tmp_path / "resumed" / "last.pt", TRAINER_FORMAT)
    assert last["epoch"] == 4 and "noise" in last["rng"]["module"] and set(last["optimizers"]) == {"flow"}
    straight = load_checkpoint(tmp_path / "straight" / "last.pt", TRAINER_FORMAT)["module"]
    assert straight.keys() == last["module"].keys()
    for k in straight:
        torch.testing.assert_close(straight[k], last["module"][k], rtol=0, atol=0)
