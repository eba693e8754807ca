"""``model=gan_weighted``: GANDI's importance weights in the discriminator's loss, not a bootstrap.

The ratio w_hat = p/q is GANDI's LSIF net, fit (or loaded on resume) exactly as GANDI fits it
(``gandi.learn.training_data.fit_or_load_ratio``), and taken on the pool as GANDI takes it
(``pool_weights``). Instead of resampling the pool Dp u Dq in proportion to w_hat, every pool
row is kept once with its weight, and D's loss on the real rows is weighted
(``WeightedGANModule``); the fake term and G's loss are the GAN's.

Normalisation. In a batch of n real rows and n fakes, D's real term is the weighted mean
sum_i w_i BCE(D(x_i), 1) / sum_i w_i, the sum over the batch. This is the paper's Eq. (igan),
sum_q w log D(x) + sum_g log(1 - D(G(z))), with the balance the paper asks for, n_g = c =
sum w, held in every batch: divided by c, the real term is the weighted mean and the fake term
the mean over n_g fakes, so D sees equal real and fake mass in each update, as in the GAN and
in GANDI's bootstrapped batches. With w = 1 it is the pool GAN's loss exactly (sum w = n; the
weights enter as BCE's ``weight`` argument, a multiplication by 1.0, so training is bit for bit
the pool GAN's). The other normalisation that reduces exactly to the pool GAN, (1/n) sum_i w_i
BCE_i with w of mean 1 over the pool, is unbiased for the epoch's objective but balanced only on
average over the epoch: on the toy a batch's real mass ranged from 0.35 n to 1.8 n (1st and
99th percentiles, seed 4), and that form failed (distance_to_p > 0.3: on one of p's modes, or
in q's third) in 5 of 10 toy seeds, against 2 of 10 for this one and 1 of 10 for GANDI. The
per-batch ratio is biased by O(1/n) and a row's weight depends on its batch-mates; a batch
whose weights are all 0 carries no real term, and D does not step on it. Since this loss does
not change when w is scaled, dividing w_hat by its mean over the pool changes no update; it
states the weights in the unweighted GAN's units (w = 1 is a row as the pool GAN counts it), so
the tensor and its logs compare across runs, and it is the scaling under which the per-pool
form above keeps the loss scale, and the optimiser's learning rates, those of the unweighted GAN.

Why the paper bootstraps. The paper (Sect. "GANDI") writes the weighted objective first and
notes that balancing it needs n_g = c = sum w generated samples, which "would require
adjusting the GAN objective function and modifying mini-batch gradient descent algorithm to use
uneven mini-batch sizes in every batch in training, which is awkward in many high-performance
NN software packages"; the bootstrap lets existing mini-batch code run unmodified, keeps the
amount of training data, and shows D balanced samples effectively drawn from p and p_g. The
reason is engineering, not statistics: a per-row weight in BCE, normalised per batch, gives the
same balance with even batches. Measured on the toy (seeds 0-4, default budget: 100 epochs,
6400 steps; the same ratio net as GANDI's, so the same w_error, 0.339 +- 0.100): distance_to_p
0.036 +- 0.031 (mean +- sd) against GANDI's 0.029 +- 0.027, within 0.013 of GANDI in every
seed; off_mode_fraction 0.041 +- 0.039 against 0.044 +- 0.036. Over seeds 5-9 both fail in
seed 5 (0.73, 0.75) and this one also in seed 7 (0.55 against 0.05). Weighting the loss does
about as well as the bootstrap, not better: each batch's real term rests on about n ESS / N
effective rows (13 of 32 at ESS 842 of 2030) where a bootstrapped batch has 32 rows of weight 1.
A step costs the GAN's (paired benchmark of training_step: ratio 0.98-1.01).
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from gandi.core.rng import Streams
from gandi.learn.generators.gan import GANModule
from gandi.learn.settings import LearnSettings
from gandi.learn.training_data import TargetInputs, fit_or_load_ratio, pool_weights

log = logging.getLogger(__name__)

WeightedTensors = tuple[torch.Tensor, torch.Tensor, torch.Tensor]  # (actions, contexts, weights (n,))


def weighted_pool(inputs: TargetInputs) -> WeightedTensors:
    """The pool Dp u Dq, each row once, with w_hat = p/q normalised to mean 1 over the pool.

    The ratio net is GANDI's, fit (or loaded) into ``checkpoint_dir/ratio.pt``; w_hat on the pool
    is GANDI's too (``pool_weights``: clipped at 0 and at ``model.importance.clip_quantile``,
    its effective sample size recorded as ``w_hat_ess``, its histogram logged). Sets
    ``inputs.ratio``, ``info["importance"]`` and ``info["w_hat_pool_mean"]`` (the divisor).
    """
    settings, info = inputs.settings, inputs.info
    actions, contexts = inputs.pool
    inputs.ratio, info["importance"] = fit_or_load_ratio(
        settings, *inputs.ratio_inputs(), inputs.checkpoint_dir / "ratio.pt", inputs.logger
    )
    w_hat = pool_weights(inputs)  # float64, >= 0
    mean = float(np.mean(w_hat))
    if not (np.isfinite(mean) and mean > 0.0):
        raise ValueError("cannot weight the pool: every importance weight is zero, negative or not finite")
    info["w_hat_pool_mean"] = round(mean, 4)
    log.info("weighted pool: %d actions, each weighted by w_hat / %.4f (its mean on the pool)", len(w_hat), mean)
    weights = torch.as_tensor(w_hat / mean, dtype=torch.float32, device=actions.device)
    return actions, contexts, weights


class WeightedGANModule(GANModule):
    """The GAN with each real row's term in D's loss weighted, the weights normalised per batch.

    Batches are (real, context, weight). D's loss is sum_i w_i BCE(D(x_i), 1) / sum_i w_i +
    (1/n) sum_j BCE(D(G(z_j)), 0) over the batch's n real rows and n fakes: the paper's Eq. (igan)
    divided by c = sum w, with n_g = c in every batch. With w = 1 it is GANModule's loss exactly.
    A batch whose weights sum to 0 has no real term; D skips its step there (Adam would still
    move on a zero gradient). The fake term, G's loss and the EMA are the GAN's.
    Only D's row weights differ from GANModule (``d_row_weights``).
    """

    def d_row_weights(self, batch: tuple[torch.Tensor, ...]) -> torch.Tensor:
        real, _, weight = batch
        n = real.shape[0]
        w = weight.reshape(n, 1).to(real.dtype)
        ones = torch.ones(n, 1, device=real.device)
        # the real rows' weights rescaled to sum to n, the number of fakes (exactly 1.0 each when w = 1);
        # 2 * mean over the 2n rows = sum_i w_i BCE(real_i, 1) / sum_i w_i + (1/n) sum_j BCE(fake_j, 0).
        # All-zero weights stay zero (the clamp only guards the division), and D then skips its step.
        return torch.cat([w * (n / w.sum().clamp_min(1e-12)), ones])


def weighted_gan_module(settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> WeightedGANModule:
    """The ModuleBuilder of ``gan_weighted``: the GAN's nets, optimisers and noise stream."""
    arch = settings.arch
    return WeightedGANModule(
        arch.discriminator(action_dim, context_shape),
        arch.generator(action_dim, context_shape),
        settings.optim,
        noise_seed=Streams(settings.train.seed).gan_noise_seed(),
    )
