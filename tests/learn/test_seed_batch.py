"""Seeds trained as one batch (``gandi.learn.training.seed_batch``, ``train.seeds``) are the seeds trained
one at a time: the same weights after the same steps (to float rounding), the same resume,
and run folders a single-seed run would write."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from gandi.learn.generators.gan import GANModule
from gandi.learn.generators.weighted_gan import WeightedGANModule
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.seed_batch import NotInStep, SeedBatchedGAN, StackedNet, batchable, fit_seed_batch
from gandi.learn.training.trainer import Callback, ShuffledBatches, Trainer, seed_everything
from gandi.run.job import run

STABLE = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)  # with the EMA generator
PAPER = OptimSettings("paper", 1e-3, 1e-3, (0.5, 0.999), None)
CASES = {  # (architecture, context shape): the toy's empty context, a vector, the conv stack's matrix
    "dense_no_context": (ArchSettings("dense", 4, (32, 32), (32, 32), (32, 32), d_activation="leaky_relu"), (0,)),
    "dense": (ArchSettings("dense", 4, (32, 32), (32, 32), (32, 32)), (6,)),
    "conv": (ArchSettings("conv", 8, (16, 32, 16), (16, 16), (16, 16), conv_filters=8, init="glorot"), (6, 3)),
}
SEEDS = (0, 1, 2)
NO_FILE = Path("/nonexistent/last.pt")


def _gan(case: str, seed: int, optim: OptimSettings = STABLE) -> GANModule:
    arch, context = CASES[case]
    seed_everything(seed)  # as gandi.learn.fitting builds a seed's module
    return GANModule(arch.discriminator(2, context), arch.generator(2, context), optim, noise_seed=1000 + seed)


def _data(case: str, n: int = 150) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(7)
    context = CASES[case][1]
    distinct = torch.randn(12, *context, generator=g)  # rows share contexts, as an episode's actions do
    return torch.rand(n, 2, generator=g) * 2 - 1, distinct[torch.randint(12, (n,), generator=g)]


def _assert_same_weights(a: torch.nn.Module, b: torch.nn.Module, atol: float = 1e-5) -> None:
    for (name, x), y in zip(a.state_dict().items(), b.state_dict().values()):
        assert torch.allclose(x.float(), y.float(), atol=atol, rtol=0), f"{name}: max diff {(x - y).abs().max():.3g}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_stacked_net_computes_each_seeds_net(case):
    nets = [_gan(case, s).discriminator for s in SEEDS]
    stacked = StackedNet(nets)
    x, c = torch.randn(3, 10, 2), _data(case, 30)[1].reshape(3, 10, *CASES[case][1])
    expected = torch.stack([net(x[i], c[i]) for i, net in enumerate(nets)])
    assert torch.allclose(stacked(x, c), expected, atol=1e-6)
    # some of the copies: a slice of consecutive ones, or their indices
    assert torch.allclose(stacked(x[1:], c[1:], slice(1, 3)), expected[1:], atol=1e-6)
    assert torch.allclose(stacked(x[::2], c[::2], torch.tensor([0, 2])), expected[::2], atol=1e-6)


@pytest.mark.parametrize("case, optim", [("dense_no_context", STABLE), ("dense", PAPER), ("conv", STABLE)])
def test_100_batched_steps_give_each_seed_the_weights_of_its_own_run(case, optim):
    data = _data(case)
    alone = []
    for seed in SEEDS:
        module = _gan(case, seed, optim)
        Trainer(max_epochs=None, max_steps=100, seed=seed).fit(module, ShuffledBatches(data, 32))
        alone.append(module)
    batched = [_gan(case, seed, optim) for seed in SEEDS]
    trainers = [Trainer(max_epochs=None, max_steps=100, seed=seed) for seed in SEEDS]
    results = fit_seed_batch(trainers, batched, [ShuffledBatches(data, 32) for _ in SEEDS], [NO_FILE] * 3)
    assert [r.steps for r in results] == [100] * 3 and [t.epoch for t in trainers] == [20] * 3  # 5 batches an epoch
    for a, b in zip(alone, batched):
        _assert_same_weights(a, b)
    assert not torch.allclose(batched[0].generator.head[0].weight, batched[1].generator.head[0].weight)


@pytest.mark.parametrize("case", ["dense", "conv"])  # conv: the encoders' Adam state is each seed's own
def test_a_batch_resumes_from_each_seeds_last_pt_as_a_single_run_would(tmp_path, case):
    data = _data(case)

    def trainers(max_epochs: int, root: Path) -> list[Trainer]:
        return [Trainer(max_epochs=max_epochs, seed=s, callbacks=[ModelCheckpoint(root / f"seed{s}")]) for s in SEEDS]

    first = [_gan(case, s) for s in SEEDS]
    fit_seed_batch(
        trainers(3, tmp_path),
        first,
        [ShuffledBatches(data, 32) for _ in SEEDS],
        [tmp_path / f"seed{s}" / "last.pt" for s in SEEDS],
    )
    # a fresh batch of the seeds goes on from their last.pt files; seed 2 alone from its own, as a single run
    resumed = [_gan(case, s) for s in SEEDS[:2]]
    fit_seed_batch(
        trainers(6, tmp_path)[:2],
        resumed,
        [ShuffledBatches(data, 32) for _ in SEEDS[:2]],
        [tmp_path / f"seed{s}" / "last.pt" for s in SEEDS[:2]],
    )
    single = _gan(case, 2)
    Trainer(max_epochs=6, seed=2).fit(single, ShuffledBatches(data, 32), resume_from=tmp_path / "seed2" / "last.pt")
    for seed, module in zip(SEEDS, [*resumed, single]):
        straight = _gan(case, seed)
        Trainer(max_epochs=6, seed=seed).fit(straight, ShuffledBatches(data, 32))
        _assert_same_weights(straight, module)


RAGGED = {0: 37, 1: 50, 2: 64}  # each seed its own episodes: 3, 4 and 4 batches of 16, the last of 5, 2 and 16 rows


def _ragged(case: str) -> dict[int, ShuffledBatches]:
    return {s: ShuffledBatches(_data(case, n), 16) for s, n in RAGGED.items()}


def _assert_close_weights(a: torch.nn.Module, b: torch.nn.Module, margin: float = 1e-4) -> None:
    """Equal up to float rounding, on any machine's kernels: a margin relative to the weights' scale
    (a step taken or missed moves a weight by about the learning rate, 1e-3)."""
    for (name, x), y in zip(a.state_dict().items(), b.state_dict().values()):
        if x.is_floating_point():
            scale = max(1.0, float(x.abs().max()))
            assert torch.allclose(x, y, atol=margin * scale, rtol=0), f"{name}: max diff {(x - y).abs().max():.3g}"


@pytest.mark.parametrize(
    "case, optim, budget",
    [
        ("dense", PAPER, {"max_epochs": 4}),
        ("dense_no_context", STABLE, {"max_epochs": 4}),  # the EMA: each seed's warm-up at its own count
        ("conv", STABLE, {"max_epochs": None, "max_steps": 10}),  # each seed stops at its own 10th step
    ],
)
def test_seeds_with_different_rows_train_as_their_own_runs(case, optim, budget):
    alone = {}
    for seed, source in _ragged(case).items():
        trainer = Trainer(seed=seed, **budget)
        alone[seed] = (_gan(case, seed, optim), trainer)
        trainer.fit(alone[seed][0], source)
    batched = [_gan(case, s, optim) for s in SEEDS]
    trainers = [Trainer(seed=s, **budget) for s in SEEDS]
    results = fit_seed_batch(trainers, batched, list(_ragged(case).values()), [NO_FILE] * 3)
    for seed, module, trainer, result in zip(SEEDS, batched, trainers, results):
        single_module, single = alone[seed]
        assert (trainer.epoch, trainer.global_step) == (single.epoch, single.global_step)
        assert (result.epochs, result.steps) == (single.epoch, single.global_step)
        assert int(module.ema_updates) == int(single_module.ema_updates)
        _assert_close_weights(single_module, module)
    assert [t.global_step for t in trainers] == ([12, 16, 16] if budget["max_epochs"] else [10, 10, 10])


def test_a_seed_with_no_batch_at_a_step_keeps_its_weights_adam_and_ema():
    members = [_gan("dense", s) for s in SEEDS]
    trainers = [Trainer(max_epochs=1, seed=s) for s in SEEDS]
    for t, m in zip(trainers, members):
        t.start(m)
    batch = SeedBatchedGAN(members, [t.optimizers for t in trainers])
    real, context = _data("dense", 16)
    batch.training_step([(real, context)] * 3)

    def seed1() -> list[torch.Tensor]:
        nets = (batch.discriminator, batch.generator, batch.ema)
        state = [p[1].clone() for net in nets if net is not None for p in net.stacked]
        for adam in batch.adam.values():
            state += [t.clone() for t in (*adam.steps[1], *adam.moments[1][0], *adam.moments[1][1])]
        return state

    before, noise = seed1(), members[1].noise.get_state()
    out = batch.training_step([(real, context), None, (real[:5], context[:5])])
    assert all(torch.equal(a, b) for a, b in zip(before, seed1()))
    assert torch.equal(members[1].noise.get_state(), noise)  # it drew no noise
    assert batch.ema_updates == [2, 1, 2] and all(adam.counts == [2, 1, 2] for adam in batch.adam.values())
    assert float(out["loss_d"][1]) == 0.0 and float(out["loss_d"][2]) > 0


def test_ragged_seeds_checkpoint_and_resume_as_single_runs(tmp_path):
    def trainer(seed: int, max_epochs: int, root: Path) -> Trainer:
        return Trainer(max_epochs=max_epochs, seed=seed, callbacks=[ModelCheckpoint(root / f"seed{seed}")])

    root, sources = tmp_path / "batch", _ragged("dense")
    last = [root / f"seed{s}" / "last.pt" for s in SEEDS]
    # 2 epochs: seeds 0 and 1 batched, seed 2 alone; then all three batched on to 4 from their last.pt
    fit_seed_batch(
        [trainer(s, 2, root) for s in (0, 1)], [_gan("dense", s) for s in (0, 1)], [sources[0], sources[1]], last
    )
    trainer(2, 2, root).fit(_gan("dense", 2), sources[2])
    resumed = [_gan("dense", s) for s in SEEDS]
    fit_seed_batch([trainer(s, 4, root) for s in SEEDS], resumed, list(sources.values()), last)
    for seed, module in zip(SEEDS, resumed):
        straight = _gan("dense", seed)
        trainer(seed, 4, tmp_path / "alone").fit(straight, sources[seed])
        _assert_close_weights(straight, module)
        alone = sorted(p.name for p in (tmp_path / "alone" / f"seed{seed}").iterdir())
        assert sorted(p.name for p in last[seed].parent.iterdir()) == alone
    # a single-seed run goes on from a batched seed's last.pt as from its own
    single = _gan("dense", 1)
    Trainer(max_epochs=6, seed=1).fit(single, sources[1], resume_from=last[1])
    straight = _gan("dense", 1)
    Trainer(max_epochs=6, seed=1).fit(straight, sources[1])
    _assert_close_weights(straight, single)


class _StopAt(Callback):
    def __init__(self, epoch: int):
        self.epoch = epoch

    def on_epoch_end(self, trainer, module, metrics) -> None:
        trainer.should_stop = trainer.should_stop or trainer.epoch >= self.epoch


def test_a_seed_stopped_by_its_callbacks_stops_and_the_others_go_on():
    stops = {0: 4, 1: 2, 2: 4}
    batched = [_gan("dense", s) for s in SEEDS]
    trainers = [Trainer(max_epochs=4, seed=s, callbacks=[_StopAt(stops[s])]) for s in SEEDS]
    fit_seed_batch(trainers, batched, list(_ragged("dense").values()), [NO_FILE] * 3)
    assert [t.epoch for t in trainers] == [4, 2, 4]
    for seed, module in zip(SEEDS, batched):
        alone = _gan("dense", seed)
        Trainer(max_epochs=4, seed=seed, callbacks=[_StopAt(stops[seed])]).fit(alone, _ragged("dense")[seed])
        _assert_close_weights(alone, module)


def test_seeds_at_different_epochs_are_not_batched(tmp_path):
    data = _data("dense")
    Trainer(max_epochs=2, seed=1, callbacks=[ModelCheckpoint(tmp_path / "seed1")]).fit(
        _gan("dense", 1), ShuffledBatches(data, 32)
    )
    with pytest.raises(NotInStep, match="different epochs"):
        fit_seed_batch(
            [Trainer(max_epochs=4, seed=s) for s in (0, 1)],
            [_gan("dense", s) for s in (0, 1)],
            [ShuffledBatches(data, 32)] * 2,
            [NO_FILE, tmp_path / "seed1" / "last.pt"],
        )


def test_only_plain_gans_of_one_architecture_batch():
    arch, context = CASES["dense"]
    weighted = WeightedGANModule(arch.discriminator(2, context), arch.generator(2, context), STABLE)
    assert batchable([_gan("dense", 0), _gan("dense", 1)])
    assert not batchable([_gan("dense", 0)])  # one seed trains as it always has
    assert not batchable([_gan("dense", 0), weighted])  # its D step skips all-zero batches: one at a time
    assert not batchable([_gan("dense", 0), _gan("dense", 1, PAPER)])
    assert not batchable([_gan("dense", 0), _gan("conv", 1)])
    with pytest.raises(ValueError, match="plain GANs"):
        SeedBatchedGAN([_gan("dense", 0)], [{}])


TOY = [
    "domain=toy_gmm",
    "domain.n_p=300",
    "train.max_epochs=3",
    "eval.n_samples=300",
    "eval.ratio_points=300",
    "train.histograms=false",
    "train.figure_every=1000",
]
NOT_COMPARED = (  # timings, when they were launched, and which seeds shared the batch
    "provenance",
    "seconds",
    "stage_seconds",
    "train_seconds",
    "steps_per_second",
    "targets_seconds",
    "trained_with_seeds",
)


def _comparable(results: dict) -> dict:
    out = {k: v for k, v in results.items() if k not in NOT_COMPARED}
    out["training"] = {k: v for k, v in results["training"].items() if k not in NOT_COMPARED}
    out["training"].get("importance", {}).pop("seconds", None)
    return out


@pytest.mark.parametrize("model", ["gan", "cvae"])  # batched, and one seed after another
def test_a_seeds_job_writes_the_run_folders_of_its_seeds_alone(compose_cfg, tmp_path, model):
    both = run(compose_cfg(*TOY, f"model={model}", "train.seeds=[0,2]"), tmp_path / "job")
    batched = [both["seeds"][s]["training"].get("trained_with_seeds") for s in (0, 2)]
    assert batched == ([[0, 2], [0, 2]] if model == "gan" else [None, None])
    assert sorted(both["seeds"]) == [0, 2]
    for seed in (0, 2):
        folder = tmp_path / "job" / f"seed{seed}"
        alone = run(compose_cfg(*TOY, f"model={model}", f"seed={seed}"), tmp_path / f"alone{seed}")
        written = json.loads((folder / "results.json").read_text())
        assert written == both["seeds"][seed] and written["seed"] == seed
        a, b = _comparable(alone), _comparable(written)
        assert a["distance_to_p"] == pytest.approx(b["distance_to_p"], abs=1e-3)
        # rounded to 3 decimals from values that differ by float rounding (~6e-8): one step apart at most
        assert a["training"].pop("spread_share") == pytest.approx(b["training"].pop("spread_share"), abs=1.5e-3)
        assert {k: v for k, v in a.items() if k not in ("distance_to_p", "mmd_to_p", "off_mode_fraction")} == {
            k: v for k, v in b.items() if k not in ("distance_to_p", "mmd_to_p", "off_mode_fraction")
        }
        assert (folder / "config_resolved.yaml").read_text() == (
            tmp_path / f"alone{seed}" / "config_resolved.yaml"
        ).read_text()
        assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == sorted(
            p.name for p in (tmp_path / f"alone{seed}" / "checkpoints").iterdir()
        )
    # relaunched: every seed is finished already, nothing reruns
    stamp = (tmp_path / "job" / "seed0" / "results.json").stat().st_mtime_ns
    assert run(compose_cfg(*TOY, f"model={model}", "train.seeds=[0,2]"), tmp_path / "job") == both
    assert (tmp_path / "job" / "seed0" / "results.json").stat().st_mtime_ns == stamp
