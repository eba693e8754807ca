"""The Trainer: budgets, per-epoch checkpoints, exact resume, and checkpoint errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gandi.core.errors import CheckpointError, ConfigError
from gandi.learn.generators.gan import GANModule
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.settings import TrainSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, TRAINER_FORMAT, load_checkpoint
from gandi.learn.training.trainer import Callback, ShuffledBatches, Trainer

ARCH = ArchSettings(
    "dense", noise_dim=4, d_hidden=(32, 32), g_hidden=(32, 32), w_hidden=(32, 32), d_activation="leaky_relu"
)
STABLE = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)


def _data(n: int = 100) -> ShuffledBatches:
    g = torch.Generator().manual_seed(0)
    return ShuffledBatches((torch.randn(n, 2, generator=g), torch.zeros(n, 0)), batch_size=32)


def _module() -> GANModule:
    torch.manual_seed(0)  # initial weights, as the pipeline seeds before building a module
    return GANModule(ARCH.discriminator(2, (0,)), ARCH.generator(2, (0,)), STABLE, noise_seed=11)


def _fit(ckpt_dir: Path, max_epochs: int, callbacks=(), **kw) -> Trainer:
    trainer = Trainer(max_epochs=max_epochs, seed=3, callbacks=[ModelCheckpoint(ckpt_dir, **kw), *callbacks])
    trainer.fit(_module(), _data(), resume_from=ckpt_dir / "last.pt")
    return trainer


def _generator_weights(path: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(path, GENERATOR_FORMAT)["generator"]


def test_a_checkpoint_for_every_epoch_and_a_full_last(tmp_path):
    trainer = _fit(tmp_path, max_epochs=5)
    assert sorted(p.name for p in tmp_path.glob("epoch_*.pt")) == [f"epoch_00{i}.pt" for i in range(1, 6)]
    last = load_checkpoint(tmp_path / "last.pt", TRAINER_FORMAT)
    assert last["epoch"] == 5 and last["global_step"] == 5 * 4 == trainer.global_step  # 100 rows / 32 = 4 batches
    assert set(last["optimizers"]) == {"d", "g"} and {"torch", "shuffle"} <= set(last["rng"])
    # per-epoch files hold the generator only (the conv nets are large)
    epoch = load_checkpoint(tmp_path / "epoch_003.pt", GENERATOR_FORMAT)
    assert all(k.startswith(("context.", "head.")) for k in epoch["generator"])
    assert "optimizers" not in epoch


def test_checkpoint_stride_keeps_the_final_epoch(tmp_path):
    _fit(tmp_path, max_epochs=5, every_n_epochs=2)
    assert sorted(p.name for p in tmp_path.glob("epoch_*.pt")) == ["epoch_002.pt", "epoch_004.pt", "epoch_005.pt"]


def test_max_steps_ends_training_mid_epoch(tmp_path):
    trainer = Trainer(max_epochs=None, max_steps=6, seed=0)
    result = trainer.fit(_module(), _data())
    assert (result.steps, result.epochs) == (6, 2)


class _DrawsGlobalNoise(Callback):
    """Uses torch's global generator between epochs, as a figure or another library might."""

    def on_epoch_end(self, trainer, module, metrics):
        torch.randn(1000)


def test_the_gan_noise_is_its_own_stream(tmp_path):
    _fit(tmp_path / "plain", max_epochs=3)
    _fit(tmp_path / "disturbed", max_epochs=3, callbacks=[_DrawsGlobalNoise()])
    a, b = (
        _generator_weights(tmp_path / "plain" / "epoch_003.pt"),
        _generator_weights(tmp_path / "disturbed" / "epoch_003.pt"),
    )
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert "noise" in load_checkpoint(tmp_path / "plain" / "last.pt", TRAINER_FORMAT)["rng"]["module"]


class _Interrupt(Callback):
    """Stops the process the way Ctrl-C would, after a given epoch."""

    def __init__(self, after_epoch: int):
        self.after_epoch = after_epoch

    def on_epoch_end(self, trainer, module, metrics):
        if trainer.epoch == self.after_epoch:
            raise KeyboardInterrupt


def test_resume_after_interruption_equals_an_uninterrupted_run(tmp_path):
    _fit(tmp_path / "straight", max_epochs=6)
    with pytest.raises(KeyboardInterrupt):
        _fit(tmp_path / "resumed", max_epochs=6, callbacks=[_Interrupt(after_epoch=3)])
    assert load_checkpoint(tmp_path / "resumed" / "last.pt", TRAINER_FORMAT)["epoch"] == 3
    assert not (tmp_path / "resumed" / "epoch_004.pt").exists()
    _fit(tmp_path / "resumed", max_epochs=6)
    for name in ("epoch_006.pt", "epoch_005.pt"):
        a, b = _generator_weights(tmp_path / "straight" / name), _generator_weights(tmp_path / "resumed" / name)
        assert a.keys() == b.keys()
        for k in a:
            torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)
    # and the interruption mattered: weights moved between epoch 3 and 6
    w3, w6 = (
        _generator_weights(tmp_path / "resumed" / "epoch_003.pt"),
        _generator_weights(tmp_path / "resumed" / "epoch_006.pt"),
    )
    assert any(not torch.equal(w3[k], w6[k]) for k in w3)


def test_resume_refuses_a_different_configuration(tmp_path):
    Trainer(max_epochs=2, seed=0, callbacks=[ModelCheckpoint(tmp_path)], fingerprint={"seed": "0"}).fit(
        _module(), _data()
    )
    trainer = Trainer(max_epochs=4, seed=0, callbacks=[ModelCheckpoint(tmp_path)], fingerprint={"seed": "1"})
    with pytest.raises(ConfigError, match=r"last.pt.*differs in: seed"):
        trainer.fit(_module(), _data(), resume_from=tmp_path / "last.pt")


def test_resume_accepts_a_key_added_since_at_its_null_default(tmp_path):
    before = {"model": repr({"name": "gandi", "importance": {"alpha": 0.0}}), "seed": "0"}
    Trainer(max_epochs=2, seed=0, callbacks=[ModelCheckpoint(tmp_path)], fingerprint=before).fit(_module(), _data())
    now = {"model": repr({"name": "gandi", "importance": {"alpha": 0.0, "node_cap": None}}), "seed": "0"}
    result = Trainer(max_epochs=3, seed=0, callbacks=[ModelCheckpoint(tmp_path)], fingerprint=now).fit(
        _module(), _data(), resume_from=tmp_path / "last.pt"
    )
    assert result.resumed_from_epoch == 2
    capped = {"model": repr({"name": "gandi", "importance": {"alpha": 0.0, "node_cap": 2.0}}), "seed": "0"}
    trainer = Trainer(max_epochs=4, seed=0, callbacks=[ModelCheckpoint(tmp_path)], fingerprint=capped)
    with pytest.raises(ConfigError, match=r"last.pt.*differs in: model"):
        trainer.fit(_module(), _data(), resume_from=tmp_path / "last.pt")


def test_truncated_checkpoint_names_the_file(tmp_path):
    _fit(tmp_path, max_epochs=1)
    path = tmp_path / "epoch_001.pt"
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(CheckpointError, match=str(path)):
        load_checkpoint(path, GENERATOR_FORMAT)


@pytest.mark.parametrize("content", [b"not a checkpoint at all", None])
def test_foreign_checkpoint_names_the_file(tmp_path, content):
    path = tmp_path / "foreign.pt"
    if content is None:  # a real torch file, but not one of ours
        torch.save({"state_dict": {}}, path)
    else:
        path.write_bytes(content)
    with pytest.raises(CheckpointError, match=str(path)):
        load_checkpoint(path, GENERATOR_FORMAT)


def test_a_trainer_checkpoint_is_not_a_generator_checkpoint(tmp_path):
    _fit(tmp_path, max_epochs=1)
    with pytest.raises(CheckpointError, match=r"last.pt: expected a 'gandi.generator/1'"):
        load_checkpoint(tmp_path / "last.pt", GENERATOR_FORMAT)


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"max_epochs": 0}, "train.max_epochs"),
        ({"max_epochs": None, "max_steps": -1}, "train.max_steps"),
        ({"max_epochs": None}, "and so is train.max_steps"),
    ],
)
def test_bad_budgets_are_named(kw, key):
    with pytest.raises(ConfigError, match=key):
        TrainSettings(**kw)


def test_a_trainer_needs_a_stopping_rule():
    with pytest.raises(ValueError, match="needs max_epochs or max_steps"):
        Trainer(max_epochs=None)


def test_logging_figures_does_not_change_training(tmp_path):
    from gandi.learn.training.callbacks import SampleFigures

    class Figures:  # a stand-in TensorBoard sink that only keeps what it is given
        def __init__(self):
            self.figures = []

        def log_figure(self, tag, figure, step):
            self.figures.append(step)

    def draw(module):
        return module.sample(torch.zeros(50, 0))  # consumes torch's random stream

    sink = Figures()
    _fit(tmp_path / "plain", max_epochs=4)
    _fit(tmp_path / "figures", max_epochs=4, callbacks=[SampleFigures(sink, "t", 1, draw)])
    assert sink.figures == [1, 2, 3, 4]
    a = _generator_weights(tmp_path / "plain" / "epoch_004.pt")
    b = _generator_weights(tmp_path / "figures" / "epoch_004.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)
