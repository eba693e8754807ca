"""From labelled search experience to a trained sampler: the model's training data
(``gandi.models``, ``gandi.training_data``), then a GAN on it, checkpointed every epoch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from gandi.callbacks import ModelCheckpoint, ProgressLog, SampleFigures, WeightHistograms
from gandi.data import ActionScaler, ContextScaler, LabelledActions
from gandi.gan import GANModule, GanOptim
from gandi.importance import RatioModule
from gandi.logger import TensorBoardLogger
from gandi.models import model_spec
from gandi.nets import ArchConfig
from gandi.plots import sample_scatter
from gandi.samplers import GeneratorSampler, Sampler, UniformSampler
from gandi.trainer import ShuffledBatches, Trainer, seed_everything
from gandi.training_data import TargetInputs

log = logging.getLogger(__name__)

def arch_config(cfg: DictConfig) -> ArchConfig:
    a = cfg.arch
    return ArchConfig(kind=a.kind, noise_dim=int(a.noise_dim), d_hidden=tuple(a.d_hidden),
                      g_hidden=tuple(a.g_hidden), w_hidden=tuple(a.w_hidden), activation=a.activation,
                      d_activation=cfg.optim.d_activation, conv_filters=int(a.conv_filters), init=str(a.init))


def gan_optim(cfg: DictConfig) -> GanOptim:
    o = cfg.optim
    return GanOptim(name=o.name, d_lr=float(o.d_lr), g_lr=float(o.g_lr), betas=tuple(o.betas),
                    ema_decay=None if o.ema_decay is None else float(o.ema_decay))


def training_fingerprint(cfg: DictConfig) -> dict[str, str]:
    """What a resumed run must share with the run that wrote ``last.pt`` (flat, plain strings)."""
    keys = ("domain", "model", "arch", "optim", "seed", "train.batch_size", "train.episodes")
    out: dict[str, str] = {}
    for key in keys:
        value = OmegaConf.select(cfg, key)
        value = OmegaConf.to_container(value, resolve=True) if isinstance(value, DictConfig) else value
        out[key] = repr(value)
    return out


@dataclass
class TrainedSampler:
    sampler: Sampler
    info: dict[str, Any] = field(default_factory=dict)
    ratio: RatioModule | None = None  # gandi only, for measuring w_hat


def _tensors(actions: np.ndarray, contexts: np.ndarray, scaler: ActionScaler, context_scaler: ContextScaler,
             device: str) -> tuple[torch.Tensor, torch.Tensor]:
    return (torch.as_tensor(scaler.to_unit(actions), dtype=torch.float32, device=device),
            torch.as_tensor(context_scaler.apply(contexts), dtype=torch.float32, device=device))


def train_sampler(cfg: DictConfig, data: LabelledActions, scaler: ActionScaler, workdir: Path,
                  logger: TensorBoardLogger | None) -> TrainedSampler:
    """Train the sampler ``cfg.model.name`` on ``data``; checkpoints go to ``workdir/checkpoints``."""
    name = cfg.model.name
    model = model_spec(name)
    if model.targets is None:
        return TrainedSampler(UniformSampler(scaler), {"generator_steps": 0, "epochs": 0})
    device, arch, optim = cfg.device, arch_config(cfg), gan_optim(cfg)
    ckpt_dir = workdir / "checkpoints"
    context_scaler = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
    inputs = TargetInputs(cfg, arch, _tensors(data.on_actions, data.on_contexts, scaler, context_scaler, device),
                          _tensors(data.off_actions, data.off_contexts, scaler, context_scaler, device), ckpt_dir,
                          logger, info={"n_on_target": data.n_on, "n_off_target": data.n_off})
    targets = model.targets(inputs)
    info, ratio = inputs.info, inputs.ratio
    info["n_train"] = int(len(targets[0]))

    action_dim, context_shape = scaler.dim, data.context_shape
    seed_everything(int(cfg.seed))  # initial weights depend on the seed only
    module = GANModule(arch.discriminator(action_dim, context_shape), arch.generator(action_dim, context_shape), optim)
    tcfg = cfg.train
    meta = {"model": name, "action_low": scaler.low.tolist(), "action_high": scaler.high.tolist(),
            "context_mean": context_scaler.mean.tolist(), "context_std": context_scaler.std.tolist()}
    callbacks = [ModelCheckpoint(ckpt_dir, every_n_epochs=tcfg.checkpoint_every, meta=meta,
                                 last_every_seconds=float(tcfg.last_every_seconds)),
                 ProgressLog("gan", float(tcfg.progress_every_seconds))]
    if logger is not None:
        targets_np = scaler.from_unit(targets[0].cpu().numpy())
        shown = slice(0, min(1000, len(targets[0])))

        def draw(m: GANModule):
            generated = scaler.from_unit(m.sample(targets[1][shown]).cpu().numpy())
            return sample_scatter(targets_np[shown], generated, f"{name}: generated vs target", scaler.low, scaler.high)

        callbacks.append(SampleFigures(logger, "samples/generated_vs_target", int(tcfg.figure_every), draw))
        if tcfg.histograms:
            callbacks.append(WeightHistograms(logger, int(tcfg.histogram_every)))
    trainer = Trainer(max_epochs=tcfg.max_epochs, max_steps=tcfg.max_steps, seed=int(cfg.seed),
                      callbacks=callbacks, logger=logger, device=device, fingerprint=training_fingerprint(cfg))
    result = trainer.fit(module, ShuffledBatches(targets, int(tcfg.batch_size)), resume_from=ckpt_dir / "last.pt")
    info.update(epochs=result.epochs, generator_steps=result.steps, train_seconds=round(result.seconds, 3),
                resumed_from_epoch=result.resumed_from_epoch,
                steps_per_second=round(result.steps_run / max(result.seconds, 1e-9), 1))
    sampler = GeneratorSampler(module.sampling_generator, scaler, context_scaler, device)
    return TrainedSampler(sampler, info, ratio)
