"""The GAN trained on on-target (or bootstrapped) actions: standard objectives, two optimiser presets.

D minimises BCE(D(real), 1) + BCE(D(G(z)), 0); G uses the non-saturating form
BCE(D(G(z)), 1) (Goodfellow et al.'s practical choice). Each ``training_step`` is one D
update followed by one G update on the same fake batch. The ``stable`` preset adds an
exponential moving average of G's weights; with it, the EMA generator is what gets
checkpointed and sampled.
"""

from __future__ import annotations

import copy
from typing import Any

import torch
import torch.nn.functional as F

from gandi.learn.nets import ConditionalNet
from gandi.learn.options import NetSpec, OptimSettings
from gandi.learn.training.trainer import TrainModule


@torch.no_grad()
def ema_step(ema: torch.nn.Module, generator: torch.nn.Module, ema_decay: float, updates: int) -> None:
    """Move ``ema``'s weights toward ``generator``'s after ``updates`` earlier moves: decay
    ``ema_decay``, warmed up as (1 + t) / (10 + t) so the first steps follow G closely."""
    decay = min(ema_decay, (1.0 + updates) / (10.0 + updates))
    torch._foreach_lerp_(list(ema.parameters()), list(generator.parameters()), 1.0 - decay)


class GANModule(TrainModule):
    """D, G and (optionally) an EMA copy of G, trained on (action, context) batches.

    Actions are in the normalised space [-1, 1]^d; ``noise_dim`` is G's input size. Training
    draws G's noise from the module's own generator seeded with ``noise_seed`` (None: torch's
    global generator), saved and restored with the Trainer's state.
    """

    discriminator: ConditionalNet
    generator: ConditionalNet
    ema: ConditionalNet | None
    ema_updates: torch.Tensor

    def __init__(self, d_spec: NetSpec, g_spec: NetSpec, optim: OptimSettings, noise_seed: int | None = None):
        super().__init__()
        self.noise = None if noise_seed is None else torch.Generator().manual_seed(noise_seed)
        self.discriminator = ConditionalNet(d_spec)
        self.generator = ConditionalNet(g_spec)
        self.optim = optim
        self.noise_dim = g_spec.in_dim
        self.ema = None
        if optim.ema_decay is not None:
            self.ema = copy.deepcopy(self.generator).requires_grad_(False)
        self.register_buffer("ema_updates", torch.zeros((), dtype=torch.long))

    def configure_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        o = self.optim
        # foreach, not fused: fused Adam rounds differently, which changes recorded runs
        # (docs/benchmarks.md, "fused Adam"). ``gandi.learn.training.seed_batch`` fuses, as it did when
        # its runs were recorded.
        return {
            "d": torch.optim.Adam(self.discriminator.parameters(), lr=o.d_lr, betas=o.betas, foreach=True),
            "g": torch.optim.Adam(self.generator.parameters(), lr=o.g_lr, betas=o.betas, foreach=True),
        }

    def d_row_weights(self, batch: tuple[torch.Tensor, ...]) -> torch.Tensor | None:
        """Weights (2n, 1) of D's BCE rows [real; fake], or None for all ones (the paper's GAN).
        D skips its step when the real rows' weights sum to 0 (``gandi.learn.generators.weighted_gan``
        overrides this)."""
        return None

    def training_step(self, batch: tuple[torch.Tensor, ...], optimizers: dict) -> dict[str, torch.Tensor]:
        real, context = batch[0], batch[1]
        n = real.shape[0]
        z = torch.randn(n, self.noise_dim, generator=self.noise).to(real.device)
        fake = self.generator(z, context)

        opt_d = optimizers["d"]
        d = self.discriminator
        features = d.context(context) if d.context.out_dim else None  # shared by the real and the fake rows
        both = None if features is None else torch.cat([features, features])
        logits = d.forward_encoded(torch.cat([real, fake.detach()]), both)
        targets = torch.cat([torch.ones(n, 1, device=real.device), torch.zeros(n, 1, device=real.device)])
        # mean over each class, summed: BCE(real, 1) + BCE(fake, 0)
        row_weights = self.d_row_weights(batch)
        loss_d = 2.0 * F.binary_cross_entropy_with_logits(logits, targets, weight=row_weights)
        opt_d.zero_grad(set_to_none=True)
        if row_weights is None or bool(row_weights[:n].sum() > 0):  # Adam would move even on a zero gradient
            loss_d.backward()
            opt_d.step()

        opt_g = optimizers["g"]
        with torch.no_grad():  # G's gradient does not pass through D's context encoder: spare its backward
            features = d.context(context) if d.context.out_dim else None
        loss_g = F.binary_cross_entropy_with_logits(d.forward_encoded(fake, features), targets[:n])
        opt_g.zero_grad(set_to_none=True)
        loss_g.backward()
        opt_g.step()
        if self.ema is not None:
            self._update_ema()
        return {"loss_d": loss_d.detach(), "loss_g": loss_g.detach()}

    def _update_ema(self) -> None:
        assert self.ema is not None and self.optim.ema_decay is not None, "an EMA generator needs optim.ema_decay"
        ema_step(self.ema, self.generator, self.optim.ema_decay, int(self.ema_updates))
        self.ema_updates += 1

    @property
    def sampling_generator(self) -> ConditionalNet:
        """The generator the evaluator uses: the EMA copy when there is one."""
        return self.ema if self.ema is not None else self.generator

    def export_weights(self) -> dict[str, Any]:
        g = self.sampling_generator
        return {"generator": g.state_dict(), "generator_spec": g.spec.to_dict()}

    def random_generators(self) -> dict[str, torch.Generator]:
        return {} if self.noise is None else {"noise": self.noise}

    @torch.no_grad()
    def sample(self, context: torch.Tensor, noise: torch.Generator | None = None) -> torch.Tensor:
        """One normalised action per context row, G's noise drawn from ``noise`` (None: torch's global one)."""
        g = self.sampling_generator
        z = torch.randn(context.shape[0], self.noise_dim, generator=noise).to(context.device)
        return g(z, context)
