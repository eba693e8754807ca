"""A conditional VAE sampler (Ichter, Harrison & Pavone, ICRA 2018): a baseline for GANDI.

An encoder q(z | x, c) gives the mean and log-variance of a diagonal Gaussian over the latent z
(of size ``arch.noise_dim``); a decoder p(x | z, c) maps z back to an action in [-1, 1]^d. Training
minimises the negative ELBO per row,

    ||x - dec(z, c)||^2 / (2 decoder_std^2) + beta * KL(q(z | x, c) || N(0, I)),   z ~ q(z | x, c),

i.e. a Gaussian decoder of fixed std ``decoder_std``; decoder_std^2 = 0.5 is "MSE summed over the
action dims + beta * KL". Sampling draws z ~ N(0, I) and returns the decoder's mean, with no output
noise: the decoder is exported as the ``generator`` net (noise, context) -> action, so
``GeneratorSampler`` loads and samples it exactly as it does a GAN's generator.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from gandi.core.rng import Streams
from gandi.learn.nets import ConditionalNet
from gandi.learn.options import ArchSettings, CVAESettings, NetSpec, OptimSettings
from gandi.learn.settings import LearnSettings
from gandi.learn.training.trainer import TrainModule


def encoder_spec(arch: ArchSettings, action_dim: int, context_shape: Sequence[int]) -> NetSpec:
    """q(z | x, c): the discriminator's shape (hidden sizes, activation), 2 * noise_dim outputs."""
    return NetSpec(
        arch.kind,
        action_dim,
        2 * arch.noise_dim,
        tuple(context_shape),
        arch.d_hidden,
        arch.d_activation,
        arch.conv_filters,
        arch.init,
    )


class CVAEModule(TrainModule):
    """Encoder and decoder trained jointly on (action, context[, weight]) batches.

    One Adam over both nets with the ``optim`` preset's generator settings (``g_lr``, ``betas``);
    its ``d_lr`` and ``ema_decay`` are GAN settings and unused here. The reparameterisation noise
    comes from the module's own generator seeded with ``noise_seed`` (None: torch's global one),
    saved and restored with the Trainer's state. A third batch tensor, if present, weights each
    row's loss.
    """

    def __init__(
        self,
        encoder: NetSpec,
        decoder: NetSpec,
        optim: OptimSettings,
        options: CVAESettings = CVAESettings(),
        noise_seed: int | None = None,
    ):
        super().__init__()
        if encoder.in_dim != decoder.out_dim or encoder.out_dim != 2 * decoder.in_dim:
            raise ValueError(
                f"encoder ({encoder.in_dim} -> {encoder.out_dim}) does not fit decoder "
                f"({decoder.in_dim} -> {decoder.out_dim}): expected action dim -> 2 * latent dim"
            )
        self.noise = None if noise_seed is None else torch.Generator().manual_seed(noise_seed)
        self.encoder = ConditionalNet(encoder)
        self.decoder = ConditionalNet(decoder)
        self.optim, self.options = optim, options
        self.noise_dim = decoder.in_dim

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"vae": torch.optim.Adam(self.parameters(), lr=self.optim.g_lr, betas=self.optim.betas, foreach=True)}

    def losses(self, x: torch.Tensor, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Per row: squared reconstruction error (summed over action dims) and KL(q || N(0, I))."""
        mean, log_var = self.encoder(x, context).chunk(2, dim=1)
        eps = torch.randn(mean.shape, generator=self.noise).to(x.device)
        z = mean + torch.exp(0.5 * log_var) * eps
        squared_error = (self.decoder(z, context) - x).square().sum(dim=1)
        kl = 0.5 * (mean.square() + log_var.exp() - 1.0 - log_var).sum(dim=1)
        return squared_error, kl

    def training_step(self, batch: Sequence[torch.Tensor], optimizers: dict) -> dict[str, torch.Tensor]:
        x, context = batch[0], batch[1]
        squared_error, kl = self.losses(x, context)
        o = self.options
        per_row = squared_error / (2.0 * o.decoder_std**2) + o.beta * kl
        loss = per_row.mean() if len(batch) < 3 else (per_row * batch[2]).sum() / batch[2].sum()
        opt = optimizers["vae"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {"loss": loss.detach(), "mse": squared_error.detach().mean(), "kl": kl.detach().mean()}

    @property
    def sampling_generator(self) -> ConditionalNet:
        """The net the evaluator samples: the decoder, fed z ~ N(0, I)."""
        return self.decoder

    def export_weights(self) -> dict[str, Any]:
        return {"generator": self.decoder.state_dict(), "generator_spec": self.decoder.spec.to_dict()}

    def random_generators(self) -> dict[str, torch.Generator]:
        return {} if self.noise is None else {"noise": self.noise}

    @torch.no_grad()
    def sample(self, context: torch.Tensor, noise: torch.Generator | None = None) -> torch.Tensor:
        """One normalised action per context row, z ~ N(0, I) drawn from ``noise`` (None: torch's global one)."""
        z = torch.randn(context.shape[0], self.noise_dim, generator=noise).to(context.device)
        return self.decoder(z, context)


def cvae_module(settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> CVAEModule:
    """The CVAE of the configured architecture (decoder shaped as G, encoder as D), its options
    from the model group (``model.beta``, ``model.decoder_std``)."""
    arch = settings.arch
    return CVAEModule(
        encoder_spec(arch, action_dim, context_shape),
        arch.generator(action_dim, context_shape),
        settings.optim,
        settings.options_as(CVAESettings),
        noise_seed=Streams(settings.train.seed).gan_noise_seed(),
    )
