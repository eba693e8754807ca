"""Several seeds of the paper's GAN trained as one batched model (``train.seeds``).

Each seed keeps what a single-seed run of it has: its own initial weights, batches, noise and
callbacks, and its own ``Trainer`` (epoch counter, shuffle generator, logger, checkpoints).
Only the arithmetic is shared. ``StackedNet`` holds S copies of a ``ConditionalNet``, every
weight stacked on a leading seed axis and run as batched matrix products, and
``SeedBatchedGAN`` runs the GAN's training step on all seeds at once, one Adam per network
over all the seeds' weights. Adam is
elementwise, and each seed's loss depends only on its own weights, so every seed's update is
the one its single-seed run makes, up to float rounding (``tests/learn/test_seed_batch.py`` checks
this).

After each epoch the stacked weights are copied back into each seed's own ``GANModule``, which
is what the seed's callbacks see and its checkpoints hold; the optimiser state is copied back
whenever a seed's ``Trainer.state_dict`` is taken (``last.pt``). So every seed's folder is
exactly a single-seed run folder: a single-seed run resumes it, and a batched run resumes
single-seed folders (``fit_seed_batch`` starts from each seed's ``last.pt``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import torch
import torch.nn.functional as F
from torch import nn

from gandi.learn.gan import GANModule, ema_step
from gandi.learn.nets import ConditionalNet
from gandi.learn.trainer import BatchSource, FitResult, ShuffledBatches, Trainer


class NotInStep(ValueError):
    """The seeds cannot train as one batch (they stand at different epochs, or differ in budget
    or batches an epoch); nothing was trained, and each can train alone."""


def batchable(modules: Sequence[nn.Module]) -> bool:
    """Whether ``modules`` can train as one batch: two or more plain GANs of one architecture."""
    if len(modules) < 2 or any(type(m) is not GANModule for m in modules):  # subclasses change the step
        return False
    gans = cast(Sequence[GANModule], modules)
    first = gans[0]
    return all(
        m.discriminator.spec == first.discriminator.spec
        and m.generator.spec == first.generator.spec
        and m.optim == first.optim
        and (m.ema is None) == (first.ema is None)
        for m in gans
    )


class StackedNet(nn.Module):
    """S copies of one ``ConditionalNet`` architecture: ``forward(x (S, B, in), c (S, B,
    *context)) -> (S, B, out)`` is every copy's forward on its own rows.

    Every weight is stacked on a leading seed axis: the dense head runs as batched matrix
    products, and the context encoder's ``forward_with`` takes the stacked weights (the conv
    stack's convolutions become batched matrix products too, each seed's distinct contexts
    encoded once)."""

    def __init__(self, nets: Sequence[ConditionalNet]):
        super().__init__()
        self.seeds = len(nets)
        self.names = [name for name, _ in nets[0].named_parameters()]  # the copies' own order
        # stacked[k][i] is seed i's k-th parameter
        self.stacked = nn.ParameterList(
            [
                nn.Parameter(torch.stack([dict(n.named_parameters())[name].detach() for n in nets]).clone())
                for name in self.names
            ]
        )
        index = {name: k for k, name in enumerate(self.names)}
        self._linear = [
            (index[name], index[name[: -len("weight")] + "bias"])
            for name in self.names
            if name.startswith("head.") and name.endswith(".weight")
        ]  # in the head's order
        self._context = {name[len("context.") :]: index[name] for name in self.names if name.startswith("context.")}
        self.head_activations = [m for m in nets[0].head if not isinstance(m, nn.Linear)]
        self.context_out = nets[0].context.out_dim
        self._encode = nets[0].context.forward_with  # a bound method: seed 0's module is not registered here

    def encode(self, c: torch.Tensor) -> torch.Tensor:
        """The context features (S, B, features), as ``ConditionalNet.context`` gives them."""
        return self._encode(c, {name: self.stacked[k] for name, k in self._context.items()})

    def head(self, x: torch.Tensor, features: torch.Tensor | None) -> torch.Tensor:
        h = x if features is None or self.context_out == 0 else torch.cat([x, features], dim=2)
        for i, (w_index, b_index) in enumerate(self._linear):
            h = torch.baddbmm(self.stacked[b_index].unsqueeze(1), h, self.stacked[w_index].transpose(1, 2))
            if i < len(self.head_activations):
                h = self.head_activations[i](h)
        return h

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        return self.head(x, self.encode(c) if self.context_out else None)

    @torch.no_grad()
    def copy_into(self, nets: Sequence[ConditionalNet]) -> None:
        """Each seed's weights into its own net (what its callbacks and checkpoints read)."""
        for i, net in enumerate(nets):
            torch._foreach_copy_([p for _, p in net.named_parameters()], [t[i] for t in self.stacked])


class SeedBatchedGAN(nn.Module):
    """The GAN step of ``GANModule.training_step`` for S seeds at once.

    Built from the seeds' own modules and their (possibly restored) optimisers, whose Adam
    state it stacks, so a resumed batch continues each seed's run exactly."""

    def __init__(self, members: Sequence[GANModule], optimizers: Sequence[dict[str, torch.optim.Optimizer]]):
        super().__init__()
        if not batchable(members):
            raise ValueError("SeedBatchedGAN needs two or more plain GANs of one architecture")
        self.members = list(members)
        self.discriminator = StackedNet([m.discriminator for m in members])
        self.generator = StackedNet([m.generator for m in members])
        self.ema = (
            StackedNet([cast(ConditionalNet, m.ema) for m in members]).requires_grad_(False)
            if members[0].ema is not None
            else None
        )
        self.ema_updates = int(members[0].ema_updates)
        self.noise_dim = members[0].noise_dim
        o = members[0].optim
        self.optimizers = {"d": _adam(self.discriminator, o.d_lr, o.betas), "g": _adam(self.generator, o.g_lr, o.betas)}
        for key, net in (("d", self.discriminator), ("g", self.generator)):
            _stack_adam_state(net, self.optimizers[key], [own[key] for own in optimizers])

    def training_step(self, batches: Sequence[tuple[torch.Tensor, ...]]) -> dict[str, torch.Tensor]:
        """One D and one G update of every seed, each on its own batch; losses (S,) per seed."""
        real = torch.stack([b[0] for b in batches])
        context = torch.stack([b[1] for b in batches])
        s, n = real.shape[:2]
        z = torch.stack([torch.randn(n, self.noise_dim, generator=m.noise) for m in self.members]).to(real.device)
        g, d = self.generator, self.discriminator
        fake = g(z, context)
        features = (
            d.encode(context) if d.context_out else None
        )  # D's context features, shared by its real and fake rows
        both = None if features is None else torch.cat([features, features], dim=1)
        logits = d.head(torch.cat([real, fake.detach()], dim=1), both)
        targets = torch.cat([torch.ones(n, 1, device=real.device), torch.zeros(n, 1, device=real.device)])
        loss_d = 2.0 * F.binary_cross_entropy_with_logits(logits, targets.expand(s, -1, -1), reduction="none").mean(
            dim=(1, 2)
        )
        opt_d, opt_g = self.optimizers["d"], self.optimizers["g"]
        opt_d.zero_grad(set_to_none=True)
        loss_d.sum().backward()  # each seed's gradient is its own loss's: the seeds share no weights
        opt_d.step()
        with torch.no_grad():  # as GANModule: G's gradient does not pass through D's context encoder
            features = d.encode(context) if d.context_out else None
        fake_logits = d.head(fake, features)
        loss_g = F.binary_cross_entropy_with_logits(fake_logits, targets[:n].expand(s, -1, -1), reduction="none").mean(
            dim=(1, 2)
        )
        opt_g.zero_grad(set_to_none=True)
        loss_g.sum().backward()
        opt_g.step()
        if self.ema is not None:
            self._update_ema()
        return {"loss_d": loss_d.detach(), "loss_g": loss_g.detach()}

    def _update_ema(self) -> None:
        decay = self.members[0].optim.ema_decay
        assert self.ema is not None and decay is not None, "an EMA generator needs optim.ema_decay"
        ema_step(self.ema, self.generator, decay, self.ema_updates)
        self.ema_updates += 1

    @torch.no_grad()
    def copy_weights_into_members(self) -> None:
        self.discriminator.copy_into([m.discriminator for m in self.members])
        self.generator.copy_into([m.generator for m in self.members])
        if self.ema is not None:
            self.ema.copy_into([cast(ConditionalNet, m.ema) for m in self.members])
        for m in self.members:
            m.ema_updates.fill_(self.ema_updates)

    def copy_optimizer_state_into(self, seed: int, optimizers: dict[str, torch.optim.Optimizer]) -> None:
        for key, net in (("d", self.discriminator), ("g", self.generator)):
            _slice_adam_state(net, self.optimizers[key], optimizers[key], seed)


def _adam(net: nn.Module, lr: float, betas: tuple[float, float]) -> torch.optim.Optimizer:
    """The seeds' Adam as one: fused where torch has it for the device (a third faster on a batch
    of small nets; the same update as GANModule's foreach Adam, up to float rounding)."""
    try:
        return torch.optim.Adam(net.parameters(), lr=lr, betas=betas, fused=True)
    except (RuntimeError, TypeError, ValueError):  # an older torch, or a device without the fused kernel
        return torch.optim.Adam(net.parameters(), lr=lr, betas=betas, foreach=True)


def _stack_adam_state(net: StackedNet, stacked: torch.optim.Optimizer, own: Sequence[torch.optim.Optimizer]) -> None:
    """Give ``stacked`` (over ``net``) the seeds' own Adam state (none before their first step)."""
    gathered: dict[torch.Tensor, list[dict[str, torch.Tensor]]] = {}
    for opt in own:
        for tensor, param in zip(net.stacked, opt.param_groups[0]["params"]):
            if param in opt.state:
                gathered.setdefault(tensor, []).append(opt.state[param])
    for tensor, states in gathered.items():
        stacked.state[tensor] = {
            "step": states[0]["step"].clone(),
            **{key: torch.stack([st[key] for st in states]) for key in ("exp_avg", "exp_avg_sq")},
        }


@torch.no_grad()
def _slice_adam_state(net: StackedNet, stacked: torch.optim.Optimizer, own: torch.optim.Optimizer, seed: int) -> None:
    """Seed ``seed``'s part of ``stacked``'s Adam state into its own optimiser."""
    for tensor, param in zip(net.stacked, own.param_groups[0]["params"]):
        if tensor in stacked.state:
            own.state[param] = {
                key: (value if key == "step" else value[seed]).clone() for key, value in stacked.state[tensor].items()
            }


def fit_seed_batch(
    trainers: Sequence[Trainer],
    modules: Sequence[GANModule],
    sources: Sequence[BatchSource],
    resume_from: Sequence[Path],
) -> list[FitResult]:
    """Train every seed's module with its own trainer, batches and callbacks, as one batch.

    Each trainer is set up as its ``fit`` would set it up (seeded shuffle generator, optimisers,
    restored from its ``last.pt``); the seeds must stand at the same epoch and share a budget."""
    for trainer, module, path in zip(trainers, modules, resume_from):
        trainer.start(module, path)
    lead = trainers[0]
    if any(
        (t.epoch, t.global_step, t.max_epochs, t.max_steps)
        != (lead.epoch, lead.global_step, lead.max_epochs, lead.max_steps)
        for t in trainers
    ):
        raise NotInStep("the seeds stand at different epochs or differ in budget")
    if len({(len(s), s.n if isinstance(s, ShuffledBatches) else None) for s in sources}) != 1:
        raise NotInStep("the seeds differ in batches an epoch or in rows (each seed its own episodes)")
    batch = SeedBatchedGAN(modules, [t.optimizers for t in trainers])
    for i, t in enumerate(trainers):  # a seed's last.pt holds its slice of the batch's Adam state
        t.before_state_dict = functools.partial(batch.copy_optimizer_state_into, i, t.optimizers)
    start_epoch, start_step, t0 = lead.epoch, lead.global_step, time.perf_counter()
    for t, m in zip(trainers, modules):
        for cb in t.callbacks:
            cb.on_fit_start(t, m)
    metrics: list[dict[str, float]] = [{} for _ in trainers]
    while not lead.budget_spent():
        metrics = _run_epoch(trainers, batch, sources)
        batch.copy_weights_into_members()
        for t, m, mt in zip(trainers, modules, metrics):
            try:
                for cb in t.callbacks:
                    cb.on_epoch_end(t, m, mt)
            except BaseException as error:
                for other, om in zip(trainers, modules):  # every seed saves its state at this epoch boundary
                    for cb in other.callbacks:
                        cb.on_exception(other, om, error)
                raise
        if any(t.should_stop for t in trainers):
            raise ValueError("a callback stopped one seed of a batch early; train such seeds one at a time")
    results = []
    for t, m, mt in zip(trainers, modules, metrics):
        for cb in t.callbacks:
            cb.on_fit_end(t, m)
        m.eval()
        results.append(
            FitResult(t.epoch, t.global_step, t.global_step - start_step, time.perf_counter() - t0, start_epoch, mt)
        )
    return results


def _run_epoch(
    trainers: Sequence[Trainer], batch: SeedBatchedGAN, sources: Sequence[BatchSource]
) -> list[dict[str, float]]:
    """One epoch of every seed, as ``Trainer._run_epoch`` runs one (each seed shuffles with its
    own generator); returns and logs each seed's mean losses."""
    lead = trainers[0]
    sums: dict[str, torch.Tensor] = {}
    batches = 0
    for seed_batches in zip(*(s.epoch(t.generator) for s, t in zip(sources, trainers))):
        out = batch.training_step(seed_batches)
        for k, v in out.items():
            sums[k] = sums[k] + v if k in sums else v
        batches += 1
        for t in trainers:
            t.global_step += 1
        if lead.max_steps is not None and lead.global_step >= lead.max_steps:
            break
    out_metrics = []
    for i, t in enumerate(trainers):
        t.epoch += 1
        metrics = {f"{t.log_prefix}{k}": float(v[i]) / batches for k, v in sums.items()}
        if t.logger is not None:
            t.logger.log_metrics(metrics, step=t.epoch)
        out_metrics.append(metrics)
    return out_metrics
