"""Importance-ratio estimation with the LSIF objective, and the bootstrap it drives.

We minimise the *mean* form of LSIF,

    J(w_hat) = 1/2 * E_q[w_hat(a)^2] - E_p[w_hat(a)],

whose minimiser is the true ratio w = p/q. With ``alpha`` > 0 it is the relative form of
RuLSIF (Yamada et al., 2011),

    J_alpha(w_hat) = alpha/2 * E_p[w_hat^2] + (1 - alpha)/2 * E_q[w_hat^2] - E_p[w_hat],

whose minimiser p / (alpha p + (1 - alpha) q) is bounded by 1/alpha even where q has no mass
that p has, the case in which the plain ratio, and LSIF's reward for it, are unbounded. (The paper's sum form
sum_q w_hat^2 - 2 sum_p w_hat has minimiser (n_p / n_q) * w; the bootstrap normalises the
weights, so both give the same resampling distribution.) The net's output is linear;
negative values are clipped to 0 wherever weights are used. Training stops early on the
same objective measured on a held-out split of both sets, the criterion for which the
ratio is the optimum, so it does not reward overfitting the few on-target samples.
"""

from __future__ import annotations

import numpy as np
import torch

from gandi.core.errors import ConfigError
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import NetSpec, RatioSettings
from gandi.learn.training.callbacks import EarlyStopping
from gandi.learn.training.trainer import PairedBatches, Trainer, TrainModule, seed_everything


def lsif_loss(w_p: torch.Tensor, w_q: torch.Tensor, alpha: float = 0.0) -> torch.Tensor:
    """Mean-form LSIF: 1/2 E_q[w^2] - E_p[w] (w_p on p samples, w_q on q samples); with
    ``alpha`` > 0, RuLSIF's alpha/2 E_p[w^2] + (1 - alpha)/2 E_q[w^2] - E_p[w]."""
    if alpha == 0.0:
        return 0.5 * (w_q**2).mean() - w_p.mean()
    return 0.5 * (alpha * (w_p**2).mean() + (1.0 - alpha) * (w_q**2).mean()) - w_p.mean()


class RatioModule(TrainModule):
    """w_hat(a, c) trained with (Ru)LSIF on (on-target, off-target) batch pairs."""

    def __init__(self, spec: NetSpec, lr: float = 1.0, alpha: float = 0.0):
        super().__init__()
        self.net = ConditionalNet(spec)
        self.lr, self.alpha = lr, alpha

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"w": torch.optim.Adadelta(self.net.parameters(), lr=self.lr)}

    def training_step(self, batch, optimizers) -> dict[str, torch.Tensor]:
        (a_p, c_p), (a_q, c_q) = batch
        loss = lsif_loss(self.net(a_p, c_p), self.net(a_q, c_q), self.alpha)
        opt = optimizers["w"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {"loss_w": loss.detach()}

    def validation_step(self, batch) -> dict[str, float]:
        (a_p, c_p), (a_q, c_q) = batch
        return {"loss_w": float(lsif_loss(self.net(a_p, c_p), self.net(a_q, c_q), self.alpha))}

    @torch.no_grad()
    def weights(self, actions: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """w_hat clipped at 0, shape (n,)."""
        return self.net(actions, context).clamp_min(0.0).squeeze(1)


def split_holdout(n: int, fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Indices (train, held-out); at least one of each when n >= 2."""
    perm = rng.permutation(n)
    n_val = min(max(1, round(fraction * n)), n - 1) if n >= 2 else 0
    return perm[n_val:], perm[:n_val]


def fit_ratio(
    spec: NetSpec,
    on_target: tuple[torch.Tensor, torch.Tensor],
    off_target: tuple[torch.Tensor, torch.Tensor],
    settings: RatioSettings,
    seed: int,
    logger=None,
    callbacks=(),
    device: str = "cpu",
) -> tuple[RatioModule, dict[str, float]]:
    """Fit w_hat = p/q from on-target (p) and off-target (q) (action, context) tensors.

    Returns the module with its best held-out weights and a summary of the fit.
    """
    rng = np.random.default_rng(seed)
    tr_p, va_p = split_holdout(len(on_target[0]), settings.val_fraction, rng)
    tr_q, va_q = split_holdout(len(off_target[0]), settings.val_fraction, rng)
    if len(va_p) == 0 or len(va_q) == 0:
        raise ConfigError(
            f"train.episodes: the importance net needs at least 2 on-target and 2 off-target samples "
            f"(got {len(on_target[0])} on-target, {len(off_target[0])} off-target)"
        )
    pick = lambda data, idx: tuple(t[torch.as_tensor(idx, device=t.device)] for t in data)  # noqa: E731
    seed_everything(seed)  # initial weights depend on the seed only
    module = RatioModule(spec, lr=settings.lr, alpha=settings.alpha)
    stopper = EarlyStopping("val/loss_w", patience=settings.patience)
    trainer = Trainer(
        max_epochs=settings.max_epochs, seed=seed, callbacks=[stopper, *callbacks], logger=logger, device=device
    )
    result = trainer.fit(
        module,
        PairedBatches(pick(on_target, tr_p), pick(off_target, tr_q), settings.batches_per_epoch),
        val=(pick(on_target, va_p), pick(off_target, va_q)),
    )
    summary = {
        "epochs": result.epochs,
        "best_epoch": stopper.best_epoch,
        "val_loss_w": stopper.best,
        "seconds": result.seconds,
        "diverged": stopper.stopped_non_finite,
        "n_on_train": len(tr_p),
        "n_off_train": len(tr_q),
    }
    return module, summary


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size (sum w)^2 / sum w^2 of the clipped weights: len(w) when all
    are equal, 1 when one weight carries everything."""
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    square_sum = float(np.sum(w * w))
    return float(np.sum(w)) ** 2 / square_sum if square_sum > 0 else 0.0


def normalise_by_group(weights: np.ndarray, groups: np.ndarray, cap: float | None = None) -> np.ndarray:
    """``weights`` (clipped at 0) over their mean within each group (``groups``: a group index
    per weight); a group whose weights are all zero stays zero. With ``cap``, each group's mean
    becomes min(its mean, cap) instead of 1: groups below the cap keep their weights."""
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    sums = np.bincount(groups, weights=w)
    means = sums / np.bincount(groups)
    scale = np.ones_like(means) if cap is None else np.minimum(means, cap)
    return np.divide(w * scale[groups], means[groups], out=np.zeros_like(w), where=means[groups] > 0)


def clip_at_quantile(weights: np.ndarray, quantile: float | None) -> np.ndarray:
    """``weights`` (clipped at 0) capped at their ``quantile``-th quantile; None leaves them."""
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    return w if quantile is None else np.minimum(w, np.quantile(w, quantile))


def bootstrap_indices(weights: np.ndarray, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """Indices drawn with replacement with probability proportional to max(w, 0).

    ``size`` defaults to len(weights): the bootstrapped set is as large as the pool.
    """
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    total = w.sum()
    if not np.isfinite(total) or total <= 0.0:
        raise ValueError("cannot bootstrap: every importance weight is zero, negative or not finite")
    return rng.choice(len(w), size=len(w) if size is None else size, replace=True, p=w / total)
