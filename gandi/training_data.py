"""What each learned sampler's GAN trains on, built from the labelled experience as tensors.

A builder takes ``TargetInputs`` and returns the (actions, contexts) the GAN is fit to, and may
add to ``inputs.info`` (the run's training summary) and set ``inputs.ratio``:

* ``on_target``: the on-target actions Dp only (the paper's GAN);
* ``pool``: Dp u Dq unweighted (isolates what the weights do);
* ``bootstrap``: GANDI's LSIF ratio w_hat = p/q fit on Dp and Dq, then Dp u Dq resampled with
  probability proportional to w_hat.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from gandi.callbacks import ProgressLog
from gandi.checkpoint import RATIO_FORMAT, load_checkpoint, save_checkpoint
from gandi.errors import CheckpointError
from gandi.importance import RatioModule, RatioTraining, bootstrap_indices, effective_sample_size, fit_ratio
from gandi.logger import TensorBoardLogger
from gandi.nets import ArchConfig
from gandi.rng import Streams

log = logging.getLogger(__name__)

Tensors = tuple[torch.Tensor, torch.Tensor]  # (actions in [-1, 1], standardised contexts)


@dataclass
class TargetInputs:
    cfg: DictConfig
    arch: ArchConfig
    on: Tensors
    off: Tensors
    checkpoint_dir: Path
    logger: TensorBoardLogger | None
    info: dict[str, Any] = field(default_factory=dict)
    ratio: RatioModule | None = None  # set by the bootstrap, for measuring w_hat

    @property
    def pool(self) -> Tensors:
        return tuple(torch.cat([a, b]) for a, b in zip(self.on, self.off))  # type: ignore[return-value]


TargetBuilder = Callable[[TargetInputs], Tensors]


def on_target(inputs: TargetInputs) -> Tensors:
    return inputs.on


def pool(inputs: TargetInputs) -> Tensors:
    return inputs.pool


def bootstrap(inputs: TargetInputs) -> Tensors:
    cfg, info, logger = inputs.cfg, inputs.info, inputs.logger
    all_actions = inputs.pool
    inputs.ratio, info["importance"] = fit_or_load_ratio(cfg, inputs.arch, inputs.on, inputs.off,
                                                         inputs.checkpoint_dir / "ratio.pt", logger)
    w_hat = inputs.ratio.weights(*all_actions).cpu().numpy()
    idx = bootstrap_indices(w_hat, Streams(int(cfg.seed)).bootstrap())
    info["bootstrap_unique"] = int(len(np.unique(idx)))
    info["w_hat_ess"] = round(effective_sample_size(w_hat), 2)
    log.info("bootstrap: %d unique of %d pool actions; effective sample size of w_hat %.1f",
             info["bootstrap_unique"], len(w_hat), info["w_hat_ess"])
    if logger is not None:
        logger.log_histogram("importance/w_hat", w_hat, step=0)
        logger.log_metrics({"importance/w_hat_ess": info["w_hat_ess"],
                            "importance/bootstrap_unique": info["bootstrap_unique"]}, step=0)
    return tuple(t[torch.as_tensor(idx, device=t.device)] for t in all_actions)  # type: ignore[return-value]


def ratio_training(cfg: DictConfig) -> RatioTraining:
    return RatioTraining(**OmegaConf.to_container(cfg.model.importance))


def fit_or_load_ratio(cfg: DictConfig, arch: ArchConfig, on: Tensors, off: Tensors, path: Path,
                      logger: TensorBoardLogger | None) -> tuple[RatioModule, dict]:
    """The importance net: fit and saved to ``path``, or loaded from it on a resumed run (so
    the bootstrapped set stays the same)."""
    spec = arch.ratio(on[0].shape[1], tuple(on[1].shape[1:]))
    settings = ratio_training(cfg)
    if path.is_file():
        state = load_checkpoint(path, RATIO_FORMAT, map_location=cfg.device)
        module = RatioModule(spec, lr=settings.lr).to(cfg.device)
        try:
            module.load_state_dict(state["module"])
        except RuntimeError as e:
            raise CheckpointError(f"{path}: does not fit this importance net: {e}") from e
        log.info("importance net loaded from %s", path)
        return module, dict(state["summary"])
    module, summary = fit_ratio(spec, on, off, settings, seed=int(cfg.seed), logger=logger,
                                callbacks=[ProgressLog("importance", float(cfg.train.progress_every_seconds))],
                                device=cfg.device)
    save_checkpoint(path, {"module": module.state_dict(), "spec": spec.to_dict(), "summary": summary}, RATIO_FORMAT)
    log.info("importance net: %d epochs, best held-out LSIF %.4f at epoch %d",
             summary["epochs"], summary["val_loss_w"], summary["best_epoch"])
    if summary["diverged"]:
        log.warning("importance net: the LSIF fit diverged (%d off-target training samples: too few to bound "
                    "it); the weights of its best held-out epoch are used", summary["n_off_train"])
    return module, summary
