"""What each learned sampler trains on, built from the labelled experience as tensors.

A builder takes ``TargetInputs`` and returns the (actions, contexts[, weights]) the model is
fit to, and may add to ``inputs.info`` (the run's training summary) and set ``inputs.ratio``:

* ``on_target``: the on-target actions Dp only (the paper's GAN);
* ``pool``: Dp u Dq unweighted (isolates what the weights do);
* ``ratio_only``: the ratio net alone (``sir``, which resamples uninformed candidates by it);
* ``bootstrap``: GANDI's LSIF ratio w_hat = p/q (or RuLSIF's relative ratio, with
  ``model.importance.alpha`` > 0) fit on Dp and Dq, then Dp u Dq resampled with probability
  proportional to w_hat (``pool_weights``, which ``gandi.learn.generators.weighted_gan`` shares). The ratio
  conditions on the sampler's context, or with ``model.importance.context=omega`` on each row's
  episode omega (``TargetInputs.ratio_inputs``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.rng import Streams
from gandi.learn.ratio.importance import (
    RatioModule,
    bootstrap_indices,
    clip_at_quantile,
    effective_sample_size,
    fit_ratio,
    normalise_by_group,
)
from gandi.learn.settings import LearnSettings
from gandi.learn.training.callbacks import ProgressLog
from gandi.learn.training.checkpoint import RATIO_FORMAT, load_checkpoint, save_checkpoint
from gandi.learn.training.logger import TensorBoardLogger

log = logging.getLogger(__name__)

Tensors = tuple[torch.Tensor, torch.Tensor]  # (actions in [-1, 1], standardised contexts)


@dataclass
class TargetInputs:
    settings: LearnSettings
    on: Tensors
    off: Tensors
    checkpoint_dir: Path
    logger: TensorBoardLogger | None
    info: dict[str, Any] = field(default_factory=dict)
    ratio: RatioModule | None = None  # set by the bootstrap, for measuring w_hat
    on_omega: torch.Tensor | None = None  # each row's episode omega, standardised (planning domains)
    off_omega: torch.Tensor | None = None

    @property
    def pool(self) -> Tensors:
        return stack_rows(self.on, self.off)

    def ratio_inputs(self) -> tuple[Tensors, Tensors]:
        """(on, off) as the importance net sees them: with the sampler's contexts, or with
        ``model.importance.context=omega`` the episodes' omegas in their place."""
        if self.settings.importance.context == "all":
            return self.on, self.off
        if self.on_omega is None or self.off_omega is None:
            raise ConfigError(
                "model.importance.context: omega needs the episodes' omegas, and the toy's data has none (got 'omega')"
            )
        return (self.on[0], self.on_omega), (self.off[0], self.off_omega)


# what a model trains on: rows of (actions, contexts) or, for a weighted loss, (actions, contexts, weights)
def stack_rows(on: Tensors, off: Tensors) -> Tensors:
    """The on-target rows, then the off-target ones: Dp u Dq in the order every builder uses."""
    return tuple(torch.cat([a, b]) for a, b in zip(on, off))  # type: ignore[return-value]


TargetBuilder = Callable[[TargetInputs], tuple[torch.Tensor, ...]]


def on_target(inputs: TargetInputs) -> Tensors:
    return inputs.on


def pool(inputs: TargetInputs) -> Tensors:
    return inputs.pool


def fit_pool_weights(inputs: TargetInputs) -> np.ndarray:
    """The ratio net fit (or loaded) into ``inputs.ratio``, and its w_hat on the pool."""
    inputs.ratio, inputs.info["importance"] = fit_or_load_ratio(
        inputs.settings, *inputs.ratio_inputs(), inputs.checkpoint_dir / "ratio.pt", inputs.logger
    )
    return pool_weights(inputs)


def ratio_only(inputs: TargetInputs) -> tuple[()]:
    """``sir``: the ratio net and its health on the pool, as GANDI fits them; no generator targets."""
    fit_pool_weights(inputs)
    return ()


def bootstrap(inputs: TargetInputs) -> Tensors:
    settings, info, logger = inputs.settings, inputs.info, inputs.logger
    all_actions = inputs.pool
    w_hat = fit_pool_weights(inputs)
    idx = bootstrap_indices(w_hat, Streams(settings.train.seed).bootstrap())
    info["bootstrap_unique"] = int(len(np.unique(idx)))
    log.info("bootstrap: %d unique of %d pool actions", info["bootstrap_unique"], len(w_hat))
    if logger is not None:
        logger.log_metrics({"importance/bootstrap_unique": info["bootstrap_unique"]}, step=0)
    return tuple(t[torch.as_tensor(idx, device=t.device)] for t in all_actions)  # type: ignore[return-value]


def pool_weights(inputs: TargetInputs) -> np.ndarray:
    """w_hat on the pool Dp u Dq, as the bootstrap and the weighted loss use it: the ratio net's
    output clipped at 0 (and at ``model.importance.clip_quantile``), with
    ``model.importance.normalise=node`` over its mean at each node (bounded by
    ``model.importance.node_cap``, when set). Records its effective
    sample size in the run's info and TensorBoard, and warns when it is below
    ``model.importance.min_ess_share`` of the pool: then a few actions carry the weights."""
    settings, info, logger = inputs.settings.importance, inputs.info, inputs.logger
    assert inputs.ratio is not None, "fit the ratio first"
    pool = stack_rows(*inputs.ratio_inputs())  # the rows of inputs.pool, in its order
    w_hat = clip_at_quantile(inputs.ratio.weights(*pool).cpu().numpy(), settings.clip_quantile)
    if settings.normalise == "node":  # a node: the rows sampled for one context
        nodes = torch.unique(inputs.pool[1].reshape(len(w_hat), -1), dim=0, return_inverse=True)[1]
        w_hat = normalise_by_group(w_hat, nodes.cpu().numpy(), settings.node_cap)
        info["nodes"] = int(nodes.max()) + 1
    ess = effective_sample_size(w_hat)
    info["w_hat_ess"] = round(ess, 2)
    info["w_hat_ess_share"] = round(ess / len(w_hat), 4)
    info["w_hat_ess_low"] = bool(ess < settings.min_ess_share * len(w_hat))
    log.info("w_hat on the pool: effective sample size %.1f of %d (%.1f%%)", ess, len(w_hat), 100 * ess / len(w_hat))
    if info["w_hat_ess_low"]:
        log.warning(
            "w_hat's effective sample size %.1f is %.1f%% of the %d pool actions, below "
            "model.importance.min_ess_share (%g): a few actions carry the weights. A bounded ratio "
            "(model.importance.alpha > 0) or model.importance.clip_quantile limits them",
            ess,
            100 * ess / len(w_hat),
            len(w_hat),
            settings.min_ess_share,
        )
    if logger is not None:
        logger.log_histogram("importance/w_hat", w_hat, step=0)
        logger.log_metrics(
            {"importance/w_hat_ess": info["w_hat_ess"], "importance/w_hat_ess_share": info["w_hat_ess_share"]}, step=0
        )
    return w_hat


def fit_or_load_ratio(
    learn: LearnSettings, on: Tensors, off: Tensors, path: Path, logger: TensorBoardLogger | None
) -> tuple[RatioModule, dict]:
    """The importance net: fit and saved to ``path``, or loaded from it on a resumed run (so
    the bootstrapped set stays the same)."""
    spec = learn.arch.ratio(on[0].shape[1], tuple(on[1].shape[1:]))
    settings, device = learn.importance, learn.train.device
    if path.is_file():
        state = load_checkpoint(path, RATIO_FORMAT, map_location=device)
        module = RatioModule(spec, lr=settings.lr, alpha=settings.alpha).to(device)
        try:
            module.load_state_dict(state["module"])
        except RuntimeError as e:
            raise CheckpointError(f"{path}: does not fit this importance net: {e}") from e
        log.info("importance net loaded from %s", path)
        return module, dict(state["summary"])
    module, summary = fit_ratio(
        spec,
        on,
        off,
        settings,
        seed=learn.train.seed,
        logger=logger,
        callbacks=[ProgressLog("importance", learn.train.progress_every_seconds)],
        device=device,
    )
    save_checkpoint(path, {"module": module.state_dict(), "spec": spec.to_dict(), "summary": summary}, RATIO_FORMAT)
    log.info(
        "importance net: %d epochs, best held-out LSIF %.4f at epoch %d",
        summary["epochs"],
        summary["val_loss_w"],
        summary["best_epoch"],
    )
    if summary["diverged"]:
        log.warning(
            "importance net: the LSIF fit diverged (%d off-target training samples: too few to bound "
            "it); the weights of its best held-out epoch are used",
            summary["n_off_train"],
        )
    return module, summary
