"""P_hat(feasible | context, action): a classifier fit on every draw of the experience's searches.

The ratio w_hat is fit on the tree's edges, which are all feasible; the searches drew many more
actions that the domain refused (``gandi.plan.experience.Draws``). This net learns from all of
them: a ``ConditionalNet`` of the ratio's shape with one logit, fit with the binary cross-entropy
on the draws of 1 - ``val_fraction`` of the episodes (its output bias starting at their
feasible share, an epoch a fixed number of batches) and early-stopped on the held-out
episodes' log loss. Its held-out quality (AUC, log loss against the constant's, calibration)
goes into the run's info and TensorBoard. ``FeasibilityScorer`` evaluates it at planning time
in the units the ratio scores in; ``model.feasibility`` makes sir weigh its candidates by
w_hat * P_hat ** ``model.feasibility_power``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from gandi.core.errors import ConfigError
from gandi.core.rng import Streams
from gandi.core.stats import auc
from gandi.learn.nets import ConditionalNet
from gandi.learn.numpy_head import DenseHead, ScaledNet
from gandi.learn.options import FeasibilitySettings, NetSpec
from gandi.learn.settings import LearnSettings
from gandi.learn.training.callbacks import EarlyStopping, ProgressLog
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training.trainer import ShuffledBatches, Trainer, TrainModule, seed_everything
from gandi.learn.training_job import Targets
from gandi.plan.data import ActionScaler, ContextScaler, LabelledDraws, scalers_from_meta, scalers_to_meta

log = logging.getLogger(__name__)

CALIBRATION_BINS = 10
QUALITY_SCALARS = ("auc", "log_loss", "log_loss_constant", "ece")  # what TensorBoard shows of the held-out quality


class FeasibilityModule(TrainModule):
    """The logit of P(feasible | action, context), fit with the binary cross-entropy."""

    def __init__(self, spec: NetSpec, lr: float = 1e-3, metric: str = "loss"):
        super().__init__()
        self.net = ConditionalNet(spec)
        self.lr, self.metric = lr, metric

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"f": torch.optim.Adam(self.net.parameters(), lr=self.lr)}

    def loss(self, batch: tuple[torch.Tensor, ...]) -> torch.Tensor:
        actions, contexts, feasible = batch
        return F.binary_cross_entropy_with_logits(self.net(actions, contexts).squeeze(1), feasible)

    def training_step(self, batch, optimizers) -> dict[str, torch.Tensor]:
        loss = self.loss(batch)
        opt = optimizers["f"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {self.metric: loss.detach()}

    def validation_step(self, batch) -> dict[str, float]:
        return {self.metric: float(self.loss(batch))}

    @torch.no_grad()
    def probabilities(self, actions: torch.Tensor, contexts: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(actions, contexts).squeeze(1))


def log_loss(p: np.ndarray, labels: np.ndarray) -> float:
    p = np.clip(np.asarray(p, float), 1e-7, 1 - 1e-7)
    y = np.asarray(labels, float)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))


def calibration(p: np.ndarray, labels: np.ndarray, bins: int = CALIBRATION_BINS) -> tuple[float, list[list[float]]]:
    """The expected calibration error over ``bins`` equal-width bins of P_hat, and each non-empty
    bin's [mean P_hat, feasible share, count]."""
    p, y = np.asarray(p, float), np.asarray(labels, float)
    which = np.minimum((p * bins).astype(int), bins - 1)
    rows, error = [], 0.0
    for b in range(bins):
        mask = which == b
        if mask.any():
            rows.append([round(float(p[mask].mean()), 4), round(float(y[mask].mean()), 4), int(mask.sum())])
            error += mask.sum() * abs(p[mask].mean() - y[mask].mean())
    return float(error / max(len(p), 1)), rows


def held_out_quality(p: np.ndarray, labels: np.ndarray, train_share: float) -> dict[str, Any]:
    """P_hat's quality on held-out draws: AUC, log loss, the log loss of the constant training
    share, and calibration."""
    ece, bins = calibration(p, labels)
    area = auc(p, labels)
    return {
        "auc": None if area is None else round(area, 4),
        "log_loss": round(log_loss(p, labels), 4),
        "log_loss_constant": round(log_loss(np.full(len(labels), train_share), labels), 4),
        "ece": round(ece, 4),
        "calibration": bins,
        "n_val": int(len(labels)),
        "val_feasible_share": round(float(np.mean(labels)), 4) if len(labels) else None,
    }


def split_episodes(episode: np.ndarray, fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (train, held-out), holding out whole episodes: at least one of each kind when
    there are two episodes or more."""
    episodes = np.unique(episode)
    if len(episodes) < 2:
        raise ConfigError(
            f"train.episodes: the feasibility model holds out whole episodes and needs at least 2 (got {len(episodes)})"
        )
    n_val = min(max(1, round(fraction * len(episodes))), len(episodes) - 1)
    held = np.isin(episode, rng.permutation(episodes)[:n_val])
    return np.flatnonzero(~held), np.flatnonzero(held)


def fit_feasibility(
    spec: NetSpec,
    draws: LabelledDraws,
    scaler: ActionScaler,
    context_scaler: ContextScaler,
    settings: FeasibilitySettings,
    seed: int,
    logger: TensorBoardLogger | None = None,
    progress_every_seconds: float = 10.0,
    device: str = "cpu",
    name: str = "feasibility",
) -> tuple[FeasibilityModule, dict[str, Any]]:
    """Fit P_hat on ``draws`` (actions scaled by ``scaler``, contexts by ``context_scaler``, the
    ratio's); returns the module at its best held-out epoch and a summary of the fit. ``name``
    prefixes its TensorBoard tags and log lines (the base reach is such a classifier too)."""
    train, held = split_episodes(draws.episode, settings.val_fraction, Streams(seed).feasibility_split())

    def tensors(idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        return (
            torch.as_tensor(scaler.to_unit(draws.actions[idx]), dtype=torch.float32, device=device),
            torch.as_tensor(context_scaler.apply(draws.contexts[idx]), dtype=torch.float32, device=device),
            torch.as_tensor(draws.feasible[idx], dtype=torch.float32, device=device),
        )

    seed_everything(seed)
    module = FeasibilityModule(spec, settings.lr, metric=f"loss_{name}")
    stopper = EarlyStopping(f"val/loss_{name}", patience=settings.patience)
    trainer = Trainer(
        max_epochs=settings.max_epochs,
        seed=seed,
        callbacks=[stopper, ProgressLog(name, progress_every_seconds)],
        logger=logger,
        device=device,
        log_prefix=f"{name}/train_",
    )
    val = tensors(held)
    train_share = float(draws.feasible[train].mean())
    with torch.no_grad():  # start at the training share, not at one half
        share = min(max(train_share, 1e-4), 1 - 1e-4)
        cast(nn.Linear, module.net.head[-1]).bias.fill_(math.log(share / (1 - share)))
    batch_size = min(settings.max_batch_size, math.ceil(len(train) / settings.batches_per_epoch))
    result = trainer.fit(module, ShuffledBatches(tensors(train), batch_size), val=val)
    p = module.probabilities(*val[:2]).cpu().numpy()
    summary = {
        "epochs": result.epochs,
        "best_epoch": stopper.best_epoch,
        "seconds": round(result.seconds, 3),
        "n_draws": int(len(draws)),
        "n_train": int(len(train)),
        "feasible_share": round(float(draws.feasible.mean()), 4),
        **held_out_quality(p, draws.feasible[held], train_share),
    }
    if logger is not None:
        logger.log_metrics({f"{name}/{k}": summary[k] for k in QUALITY_SCALARS if summary[k] is not None}, step=0)
    log.info(
        "%s: %d draws (%.1f%% positive), %d epochs; held-out AUC %s, log loss %.4f (a constant's %.4f)",
        name,
        len(draws),
        100 * summary["feasible_share"],
        result.epochs,
        summary["auc"],
        summary["log_loss"],
        summary["log_loss_constant"],
    )
    return module, summary


@dataclass
class FeasibilityScorer:
    """P_hat ** ``power`` in planner units (actions in the action box, raw contexts), in numpy
    for a dense net and in torch for a conv one (``ScaledNet``)."""

    module: FeasibilityModule
    scaler: ActionScaler
    context_scaler: ContextScaler
    power: float = 1.0
    device: str = "cpu"

    def __post_init__(self) -> None:
        self.module = self.module.to(self.device).eval()
        self.head = ScaledNet(self.module.net, self.scaler, self.context_scaler, self.device)

    @property
    def dense(self) -> DenseHead | None:
        return self.head.dense

    def many(self, contexts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """P_hat ** power, shape (m, n), of ``actions`` (m, n, d) at ``contexts`` (m, ...)."""
        return self.at_inputs(*self.head.inputs(np.asarray(contexts, dtype=np.float32), actions))

    def at_inputs(self, unit: np.ndarray, scaled: np.ndarray) -> np.ndarray:
        """``many`` at inputs already scaled (``ScaledNet.inputs``)."""
        logits = self.head.outputs(unit, scaled)
        # P ** power = exp(-power * log(1 + exp(-logit))), without overflow for large |logit|
        return np.exp(-self.power * np.logaddexp(0.0, -logits))


def fit_classifier(
    draws: LabelledDraws,
    scaler: ActionScaler,
    context_scaler: ContextScaler,
    settings: LearnSettings,
    logger: TensorBoardLogger | None,
    name: str = "feasibility",
) -> tuple[FeasibilityScorer, dict[str, Any]]:
    """A classifier of ``draws`` (``fit_feasibility``) with the ratio's net shape and the run's
    seed and device, as a scorer in the units of ``scaler`` and ``context_scaler``, and its summary."""
    spec = settings.arch.ratio(draws.actions.shape[1], tuple(draws.contexts.shape[1:]))
    train = settings.train
    module, summary = fit_feasibility(
        spec,
        draws,
        scaler,
        context_scaler,
        FeasibilitySettings(),
        train.seed,
        logger,
        train.progress_every_seconds,
        train.device,
        name=name,
    )
    return FeasibilityScorer(module, scaler, context_scaler, device=train.device), summary


def classifier_entry(scorer: FeasibilityScorer) -> dict[str, Any]:
    """A classifier as a checkpoint entry: its weights, its net's spec and its scalers."""
    return {
        "module": scorer.module.state_dict(),
        "spec": scorer.module.net.spec.to_dict(),
        "meta": scalers_to_meta(scorer.scaler, scorer.context_scaler),
    }


def classifier_from_entry(
    entry: dict[str, Any], device: str = "cpu", scalers: tuple[ActionScaler, ContextScaler] | None = None
) -> FeasibilityScorer:
    """The inverse of ``classifier_entry``, on ``scalers`` where given (sir's feasibility model,
    which scores in its ratio's units); a bad entry raises KeyError, RuntimeError or TypeError."""
    module = FeasibilityModule(NetSpec.from_dict(entry["spec"]))
    module.load_state_dict(entry["module"])
    scaler, context_scaler = scalers if scalers is not None else scalers_from_meta(entry["meta"])
    return FeasibilityScorer(module, scaler, context_scaler, device=device)


def fit_draws(targets: Targets) -> FeasibilityScorer:
    """The feasibility classifier fit on a training request's draws, in its model's units (the
    targets' action box and context scaling) and of the ratio's shape; its summary goes into the
    run's info as ``feasibility``."""
    request = targets.request
    if request.draws is None:
        raise ConfigError("model.feasibility: learns from the searches' draws, and this experience has none")
    scorer, targets.inputs.info["feasibility"] = fit_classifier(
        request.draws, request.scaler, targets.context_scaler, request.settings, request.logger
    )
    return scorer
