"""Damaged files are caught and named: a truncated checkpoint says how to recover, a cached
instance is used only when its hash vouches for it, and results.json names its experience
cache by an absolute path."""

from __future__ import annotations

import hashlib
import io
import json
import logging
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from gandi.core.errors import CheckpointError
from gandi.learn.generators.gan import GANModule
from gandi.learn.generators.generator import GeneratorSampler
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.training.callbacks import ModelCheckpoint
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.learn.training.trainer import ShuffledBatches, Trainer
from gandi.plan.domains import make_planning_domain
from gandi.plan.instances import InstanceStore, hash_path

CONF = Path(__file__).resolve().parents[2] / "conf" / "domain"
ARCH = ArchSettings("dense", noise_dim=4, d_hidden=(16,), g_hidden=(16,), w_hidden=(16,), d_activation="leaky_relu")
STABLE = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)
# what the evaluator needs to rebuild a sampler from an epoch_XXX.pt (no contexts here)
META = {"action_low": [-1.0, -1.0], "action_high": [1.0, 1.0], "context_mean": [], "context_std": []}


# ---- checkpoints ------------------------------------------------------------------------
def _train(ckpt_dir: Path, max_epochs: int = 2) -> None:
    """A real (tiny) GAN fit, checkpointed as the pipeline does, resumed from ``last.pt`` if it is there."""
    torch.manual_seed(0)
    module = GANModule(ARCH.discriminator(2, (0,)), ARCH.generator(2, (0,)), STABLE, noise_seed=11)
    data = ShuffledBatches((torch.randn(64, 2, generator=torch.Generator().manual_seed(0)), torch.zeros(64, 0)), 32)
    trainer = Trainer(max_epochs=max_epochs, seed=3, callbacks=[ModelCheckpoint(ckpt_dir, meta=META)])
    trainer.fit(module, data, resume_from=ckpt_dir / "last.pt")


def _truncate(path: Path) -> bytes:
    original = path.read_bytes()
    path.write_bytes(original[: len(original) // 2])
    return original


def test_a_truncated_epoch_checkpoint_names_itself_and_the_remedy(tmp_path):
    _train(tmp_path)
    path, last = tmp_path / "epoch_001.pt", tmp_path / "last.pt"
    _truncate(path)
    with pytest.raises(CheckpointError) as error:
        GeneratorSampler.from_checkpoint(path)  # how selection and evaluation load it
    message = str(error.value)
    assert message.startswith(f"{path}: not a readable checkpoint")
    # the epoch file alone would not come back while last.pt says training is done
    assert f"delete {path} and {last} and rerun" in message
    assert "overwrite=true" in message and "new hydra.run.dir" in message


def test_a_truncated_last_checkpoint_names_itself_and_the_remedy(tmp_path):
    _train(tmp_path)
    last = tmp_path / "last.pt"
    _truncate(last)
    with pytest.raises(CheckpointError) as error:
        _train(tmp_path, max_epochs=3)  # the resume reads last.pt
    message = str(error.value)
    assert message.startswith(f"{last}: not a readable checkpoint")
    assert f"delete {last} and rerun" in message and "overwrite=true" in message


def test_the_remedy_restores_the_same_checkpoints(tmp_path):
    _train(tmp_path)
    path, last = tmp_path / "epoch_001.pt", tmp_path / "last.pt"
    weights = load_checkpoint(path, GENERATOR_FORMAT)["generator"]
    _truncate(path)
    path.unlink()
    _train(tmp_path)
    assert not path.exists()  # deleting the epoch file alone does not bring it back
    last.unlink()
    _train(tmp_path)  # as the message says: with last.pt gone too, training starts again and rewrites it
    again = load_checkpoint(path, GENERATOR_FORMAT)["generator"]
    assert again.keys() == weights.keys() and all(torch.equal(again[k], weights[k]) for k in weights)


# ---- cached instances -------------------------------------------------------------------
SEED = 4


@pytest.fixture(scope="module")
def domain():
    """The real bin packing domain: instance_from_omega, so its instances are cached."""
    return make_planning_domain(OmegaConf.load(CONF / "bin_packing.yaml"))


def _npy_bytes(omega: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, omega)
    return buf.getvalue()


def _another_valid_omega(domain, seed: int) -> np.ndarray:
    """An omega that rebuilds a valid instance, but not the seed's: a smaller object size."""
    omega = np.asarray(domain.omega(domain.instance(seed)), float)
    return np.array([omega[0], omega[1] * 0.5])


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING and r.name == "gandi.plan.instances"]


def test_an_instance_file_replaced_by_another_valid_array_is_not_used(domain, tmp_path, caplog):
    expected = domain.instance(SEED)
    assert InstanceStore(domain, tmp_path).get(SEED) == expected
    path = tmp_path / f"{SEED}.npy"
    good, recorded = path.read_bytes(), hash_path(path).read_text()
    path.write_bytes(_npy_bytes(_another_valid_omega(domain, SEED)))
    with caplog.at_level(logging.WARNING, logger="gandi.plan.instances"):
        assert InstanceStore(domain, tmp_path).get(SEED) == expected
    (message,) = _warnings(caplog)
    assert str(path) in message and "does not match its hash" in message
    assert path.read_bytes() == good and hash_path(path).read_text() == recorded  # remade and replaced


def test_an_instance_file_without_a_hash_is_not_used(domain, tmp_path, caplog):
    """An older cache: a valid .npy and no hash beside it."""
    path = tmp_path / f"{SEED}.npy"
    path.write_bytes(_npy_bytes(_another_valid_omega(domain, SEED)))
    with caplog.at_level(logging.WARNING, logger="gandi.plan.instances"):
        assert InstanceStore(domain, tmp_path).get(SEED) == domain.instance(SEED)
    (message,) = _warnings(caplog)
    assert str(path) in message and "without a hash" in message
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="gandi.plan.instances"):  # now hashed: read quietly
        assert InstanceStore(domain, tmp_path).get(SEED) == domain.instance(SEED)
    assert _warnings(caplog) == []


def test_an_instance_file_with_a_matching_hash_is_used(domain, tmp_path, caplog):
    """The hash, not the content, decides: a pair that agrees is read, not remade."""
    omega = _another_valid_omega(domain, SEED)
    path, data = tmp_path / f"{SEED}.npy", _npy_bytes(omega)
    path.write_bytes(data)
    hash_path(path).write_text(hashlib.sha256(data).hexdigest())
    with caplog.at_level(logging.WARNING, logger="gandi.plan.instances"):
        got = InstanceStore(domain, tmp_path).get(SEED)
    assert got == domain.instance_from_omega(SEED, omega) != domain.instance(SEED)
    assert _warnings(caplog) == []


# ---- results.json -----------------------------------------------------------------------
def test_results_name_the_experience_cache_absolutely(compose_cfg, tmp_path, monkeypatch):
    from gandi.run.job import run

    monkeypatch.chdir(tmp_path)  # a relative collect.cache_dir, as the default outputs/cache is
    cfg = compose_cfg("domain=bin_packing", "stage=collect", "train.episodes=1", "collect.cache_dir=cache")
    run(cfg, tmp_path / "run")
    recorded = json.loads((tmp_path / "run" / "results.json").read_text())["experience"]["cache"]
    (key_dir,) = (tmp_path / "cache" / "bin_packing").iterdir()
    assert Path(recorded).is_absolute() and Path(recorded) == key_dir.resolve()
