"""Several seeds of the paper's GAN trained as one batched model (``train.seeds``).

Each seed keeps what a single-seed run of it has: its own initial weights, batches, noise and
callbacks, and its own ``Trainer`` (epoch counter, shuffle generator, logger, checkpoints).
Only the arithmetic is shared. ``StackedNet`` holds S copies of a ``ConditionalNet``, every
weight stacked on a leading seed axis and run as batched matrix products, and
``SeedBatchedGAN`` runs the GAN's training step on all seeds at once. Each seed has its own
Adam (``SeedAdam``: its step count and moments, over its slice of the stacked weights), and
each seed's loss depends only on its own weights, so every seed's update is the one its
single-seed run makes, up to float rounding (``tests/learn/test_seed_batch.py`` checks this).

The seeds may have different numbers of rows (each learns from its own episodes), so their
epochs may have different numbers of batches and their batches different sizes. A step pads
every seed's batch to the largest one; padded rows weigh 0 and each seed's loss is the mean
over its own rows. A seed whose epoch has no batch left at a step sits it out: the step runs on
the other seeds' slices of the stacked weights, and the seed's weights, Adam state (its step
count too) and EMA are left as they were. Each seed ends its epochs, its step budget and its
early stop where its single-seed run does.

After each epoch the stacked weights are copied back into each seed's own ``GANModule``, which
is what the seed's callbacks see and its checkpoints hold; the optimiser state is copied back
whenever a seed's ``Trainer.state_dict`` is taken (``last.pt``). So every seed's folder is
exactly a single-seed run folder: a single-seed run resumes it, and a batched run resumes
single-seed folders (``fit_seed_batch`` starts from each seed's ``last.pt``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import cast

import torch
import torch.nn.functional as F
from torch import nn
from torch.optim.adam import adam as adam_update

from gandi.learn.generators.gan import GANModule, ema_step
from gandi.learn.nets import ConditionalNet
from gandi.learn.training.trainer import BatchSource, FitResult, Trainer


class NotInStep(ValueError):
    """The seeds cannot train as one batch (they stand at different epochs); nothing was
    trained, and each can train alone."""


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


Seeds = slice | torch.Tensor | None  # some seeds of a StackedNet (a slice or their indices), or all of them


def _pick(stacked: torch.Tensor, seeds: Seeds) -> torch.Tensor:
    return stacked if seeds is None else stacked[seeds]


def _seeds(active: Sequence[int], count: int) -> Seeds:
    """``active`` (ascending) of ``count`` seeds as a selector: None for all, a slice (a view of the
    stacked weights) for consecutive seeds, their indices otherwise."""
    if len(active) == count:
        return None
    if active[-1] - active[0] == len(active) - 1:
        return slice(active[0], active[-1] + 1)
    return torch.tensor(active)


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

    def encode(self, c: torch.Tensor, seeds: Seeds = None) -> torch.Tensor:
        """The context features (S, B, features), as ``ConditionalNet.context`` gives them;
        ``seeds`` picks some of the copies (c then holds their rows only)."""
        return self._encode(c, {name: _pick(self.stacked[k], seeds) for name, k in self._context.items()})

    def head(self, x: torch.Tensor, features: torch.Tensor | None, seeds: Seeds = None) -> torch.Tensor:
        h = x if features is None or self.context_out == 0 else torch.cat([x, features], dim=2)
        for i, (w_index, b_index) in enumerate(self._linear):
            w, b = _pick(self.stacked[w_index], seeds), _pick(self.stacked[b_index], seeds)
            h = torch.baddbmm(b.unsqueeze(1), h, w.transpose(1, 2))
            if i < len(self.head_activations):
                h = self.head_activations[i](h)
        return h

    def forward(self, x: torch.Tensor, c: torch.Tensor, seeds: Seeds = None) -> torch.Tensor:
        return self.head(x, self.encode(c, seeds) if self.context_out else None, seeds)

    @torch.no_grad()
    def copy_into(self, nets: Sequence[ConditionalNet]) -> None:
        """Each seed's weights into its own net (what its callbacks and checkpoints read)."""
        for i, net in enumerate(nets):
            torch._foreach_copy_([p for _, p in net.named_parameters()], [t[i] for t in self.stacked])


Batch = tuple[torch.Tensor, ...]


class SeedAdam:
    """Every seed's own Adam over its slice of a ``StackedNet``'s weights: its own step count
    and moments, so a seed that sits a step out keeps them as they were. One fused update (foreach
    where torch has no fused kernel for the device): over the stacked weights while every seed
    steps at the same count, over the stepping seeds' slices otherwise."""

    def __init__(self, net: StackedNet, own: Sequence[torch.optim.Optimizer]):
        group = own[0].param_groups[0]
        self.hyper = {
            "lr": group["lr"],
            "beta1": group["betas"][0],
            "beta2": group["betas"][1],
            "eps": group["eps"],
            "weight_decay": group["weight_decay"],
        }
        self.net = net
        device = net.stacked[0].device
        self.fused = _fused_adam_available(device)
        self.exp_avg = [torch.zeros_like(p, memory_format=torch.contiguous_format) for p in net.stacked]
        self.exp_avg_sq = [torch.zeros_like(p, memory_format=torch.contiguous_format) for p in net.stacked]
        self.params = _per_seed([p.detach() for p in net.stacked])  # params[i][k]: seed i's k-th weight
        self.moments = list(zip(_per_seed(self.exp_avg), _per_seed(self.exp_avg_sq)))
        self.steps = [[torch.zeros((), dtype=torch.float32, device=device) for _ in net.stacked] for _ in own]
        self.counts = [0] * len(own)  # each seed's steps, as self.steps holds them
        for seed, opt in enumerate(own):
            self._load(seed, opt)

    @torch.no_grad()
    def _load(self, seed: int, own: torch.optim.Optimizer) -> None:
        """Seed ``seed``'s Adam state from its own optimiser (none before its first step)."""
        for k, param in enumerate(own.param_groups[0]["params"]):
            state = own.state.get(param)
            if state:
                self.steps[seed][k].copy_(state["step"])
                self.moments[seed][0][k].copy_(state["exp_avg"])
                self.moments[seed][1][k].copy_(state["exp_avg_sq"])
                self.counts[seed] = int(state["step"])

    @torch.no_grad()
    def save(self, seed: int, own: torch.optim.Optimizer) -> None:
        """Seed ``seed``'s Adam state into its own optimiser, as its single-seed run holds it."""
        if self.counts[seed] == 0:
            return
        for k, param in enumerate(own.param_groups[0]["params"]):
            own.state[param] = {
                "step": self.steps[seed][k].clone(),
                "exp_avg": self.moments[seed][0][k].clone(),
                "exp_avg_sq": self.moments[seed][1][k].clone(),
            }

    def zero_grad(self) -> None:
        for p in self.net.stacked:
            p.grad = None

    @torch.no_grad()
    def step(self, seeds: Sequence[int]) -> None:
        """One Adam update of each seed in ``seeds`` on its slice of the gradient."""
        grads = [cast(torch.Tensor, p.grad) for p in self.net.stacked]
        if len(seeds) == len(self.counts) and len(set(self.counts)) == 1:  # in step: the stacked weights at once
            self._adam(list(self.net.stacked), grads, self.exp_avg, self.exp_avg_sq, self.steps[0])
            torch._foreach_add_([t for steps in self.steps[1:] for t in steps], 1.0)
        else:
            per_seed = _per_seed(grads)
            self._adam(
                [p for i in seeds for p in self.params[i]],
                [g for i in seeds for g in per_seed[i]],
                [m for i in seeds for m in self.moments[i][0]],
                [v for i in seeds for v in self.moments[i][1]],
                [t for i in seeds for t in self.steps[i]],
            )
        for i in seeds:
            self.counts[i] += 1

    def _adam(
        self,
        params: list[torch.Tensor],
        grads: list[torch.Tensor],
        exp_avg: list[torch.Tensor],
        exp_avg_sq: list[torch.Tensor],
        steps: list[torch.Tensor],
    ) -> None:
        adam_update(
            params,
            grads,
            exp_avg,
            exp_avg_sq,
            [],
            steps,
            foreach=not self.fused,
            fused=self.fused,
            amsgrad=False,
            maximize=False,
            **self.hyper,
        )


def _per_seed(stacked: Sequence[torch.Tensor]) -> list[list[torch.Tensor]]:
    """Each seed's views of ``stacked`` (each tensor's leading axis is the seed's)."""
    return [list(views) for views in zip(*(t.unbind(0) for t in stacked))]


def _fused_adam_available(device: torch.device) -> bool:
    """Whether torch has the fused Adam kernel for ``device`` (a third faster on a batch of
    small nets; the same update as GANModule's foreach Adam, up to float rounding)."""
    try:
        torch.optim.Adam([torch.zeros(1, device=device, requires_grad=True)], fused=True)
    except (RuntimeError, TypeError, ValueError):  # an older torch, or a device without the fused kernel
        return False
    return True


class SeedBatchedGAN(nn.Module):
    """The GAN step of ``GANModule.training_step`` for S seeds at once.

    Built from the seeds' own modules and their (possibly restored) optimisers, whose Adam
    state it takes, so a resumed batch continues each seed's run exactly."""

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
        self.ema_updates = [int(m.ema_updates) for m in members]
        self._ema_slices = (
            [(_SeedSlice(self.ema, i), _SeedSlice(self.generator, i)) for i in range(len(members))]
            if self.ema is not None
            else []
        )
        self.adam = {
            "d": SeedAdam(self.discriminator, [own["d"] for own in optimizers]),
            "g": SeedAdam(self.generator, [own["g"] for own in optimizers]),
        }

    def training_step(self, batches: Sequence[Batch | None]) -> dict[str, torch.Tensor]:
        """One D and one G update of every seed that has a batch, each on its own; losses (S,)
        per seed. A seed with no batch sits the step out: the step runs on the others' weights
        only, and its weights, Adam and EMA stay as they were (its loss reads 0)."""
        active = [i for i, b in enumerate(batches) if b is not None]
        seeds = _seeds(active, len(batches))
        real, context, weights = _padded([cast(Batch, batches[i]) for i in active])
        s, n = real.shape[:2]
        z = self._noise([self.members[i] for i in active], [len(cast(Batch, batches[i])[0]) for i in active], n)
        g, d = self.generator, self.discriminator
        fake = g(z.to(real.device), context, seeds)
        # D's context features, shared by its real and fake rows
        features = d.encode(context, seeds) if d.context_out else None
        both = None if features is None else torch.cat([features, features], dim=1)
        logits = d.head(torch.cat([real, fake.detach()], dim=1), both, seeds)
        targets = torch.cat([torch.ones(n, 1, device=real.device), torch.zeros(n, 1, device=real.device)])
        bce_d = F.binary_cross_entropy_with_logits(logits, targets.expand(s, -1, -1), reduction="none")
        # as GANModule: 2 x the mean over the 2n rows [real; fake], i.e. their sum over n
        loss_d = 2.0 * bce_d.mean(dim=(1, 2)) if weights is None else _weighted(bce_d, torch.cat([weights] * 2, 1))
        self._update("d", loss_d, active)  # each seed's gradient is its own loss's: the seeds share no weights
        with torch.no_grad():  # as GANModule: G's gradient does not pass through D's context encoder
            features = d.encode(context, seeds) if d.context_out else None
        bce_g = F.binary_cross_entropy_with_logits(
            d.head(fake, features, seeds), targets[:n].expand(s, -1, -1), reduction="none"
        )
        loss_g = bce_g.mean(dim=(1, 2)) if weights is None else _weighted(bce_g, weights)
        self._update("g", loss_g, active)
        if self.ema is not None:
            self._update_ema(active)
        return {k: _every_seed(v.detach(), active, len(batches)) for k, v in (("loss_d", loss_d), ("loss_g", loss_g))}

    @staticmethod
    def _noise(members: Sequence[GANModule], sizes: Sequence[int], n: int) -> torch.Tensor:
        """G's noise (seeds, n, noise_dim): each seed's own draws for its own rows, zeros after them."""
        z = [torch.randn(size, m.noise_dim, generator=m.noise) for m, size in zip(members, sizes)]
        if any(size != n for size in sizes):
            z = [F.pad(zi, (0, 0, 0, n - len(zi))) for zi in z]
        return torch.stack(z)

    def _update(self, key: str, loss: torch.Tensor, active: Sequence[int]) -> None:
        adam = self.adam[key]
        adam.zero_grad()
        loss.sum().backward()
        adam.step(active)

    def _update_ema(self, active: Sequence[int]) -> None:
        decay = self.members[0].optim.ema_decay
        assert self.ema is not None and decay is not None, "an EMA generator needs optim.ema_decay"
        counts = {self.ema_updates[i] for i in active}
        if len(active) == len(self.members) and len(counts) == 1:  # every seed at once
            ema_step(self.ema, self.generator, decay, counts.pop())
        else:  # each seed's warm-up at its own count
            for i in active:
                ema_step(self._ema_slices[i][0], self._ema_slices[i][1], decay, self.ema_updates[i])
        for i in active:
            self.ema_updates[i] += 1

    @torch.no_grad()
    def copy_weights_into_members(self) -> None:
        self.discriminator.copy_into([m.discriminator for m in self.members])
        self.generator.copy_into([m.generator for m in self.members])
        if self.ema is not None:
            self.ema.copy_into([cast(ConditionalNet, m.ema) for m in self.members])
        for m, count in zip(self.members, self.ema_updates):
            m.ema_updates.fill_(count)

    def copy_optimizer_state_into(self, seed: int, optimizers: dict[str, torch.optim.Optimizer]) -> None:
        for key, adam in self.adam.items():
            adam.save(seed, optimizers[key])


class _SeedSlice(nn.Module):
    """One seed's views of a ``StackedNet``'s weights, as ``parameters()`` (for ``ema_step``)."""

    def __init__(self, net: StackedNet, seed: int):
        super().__init__()
        self.views = [p.detach()[seed] for p in net.stacked]

    def parameters(self, recurse: bool = True) -> Iterator[nn.Parameter]:
        return iter(cast(list[nn.Parameter], self.views))


def _padded(batches: Sequence[Batch]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """(real (seeds, n, a), context (seeds, n, *c), row weights (seeds, n, 1) or None when the
    batches have one size n). A smaller batch is padded with zero actions and copies of its first
    context (the conv encoder meets no new context). Row weights are 1 / the batch's own rows on
    its rows and 0 on padding."""
    sizes = [len(b[0]) for b in batches]
    n = max(sizes)
    if min(sizes) == n:
        return torch.stack([b[0] for b in batches]), torch.stack([b[1] for b in batches]), None
    real = torch.stack([torch.cat([b[0], b[0].new_zeros((n - len(b[0]), *b[0].shape[1:]))]) for b in batches])
    context = torch.stack([torch.cat([b[1], b[1][:1].expand(n - len(b[1]), *b[1].shape[1:])]) for b in batches])
    rows = torch.tensor(sizes, dtype=real.dtype, device=real.device)
    weights = (torch.arange(n, device=rows.device) < rows[:, None]).to(rows.dtype) / rows[:, None]
    return real, context, weights.unsqueeze(-1)


def _every_seed(values: torch.Tensor, active: Sequence[int], count: int) -> torch.Tensor:
    """The active seeds' ``values`` as (count,), 0 for the others."""
    if len(active) == count:
        return values
    return values.new_zeros(count).index_copy_(0, torch.tensor(active, device=values.device), values)


def _weighted(bce: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Each seed's weighted sum of its BCE rows (S, rows, 1) -> (S,)."""
    return (bce * weights).sum(dim=(1, 2))


def fit_seed_batch(
    trainers: Sequence[Trainer],
    modules: Sequence[GANModule],
    sources: Sequence[BatchSource],
    resume_from: Sequence[Path],
) -> list[FitResult]:
    """Train every seed's module with its own trainer, batches and callbacks, as one batch.

    Each trainer is set up as its ``fit`` would set it up (seeded shuffle generator, optimisers,
    restored from its ``last.pt``); the seeds must stand at the same epoch. Each runs its own
    budget and stops when its callbacks stop it, as its ``fit`` would; the others go on."""
    for trainer, module, path in zip(trainers, modules, resume_from):
        trainer.start(module, path)
    if len({t.epoch for t in trainers}) != 1:
        raise NotInStep("the seeds stand at different epochs")
    batch = SeedBatchedGAN(modules, [t.optimizers for t in trainers])
    for i, t in enumerate(trainers):  # a seed's last.pt holds its slice of the batch's Adam state
        t.before_state_dict = functools.partial(batch.copy_optimizer_state_into, i, t.optimizers)
    starts, t0 = [(t.epoch, t.global_step) for t in trainers], time.perf_counter()
    for t, m in zip(trainers, modules):
        for cb in t.callbacks:
            cb.on_fit_start(t, m)
    metrics: list[dict[str, float]] = [{} for _ in trainers]
    while seeds := [i for i, t in enumerate(trainers) if not t.budget_spent() and not t.should_stop]:
        for i, mt in _run_epoch(trainers, batch, sources, seeds).items():
            metrics[i] = mt
        batch.copy_weights_into_members()
        _epoch_end(trainers, modules, metrics, seeds)
    results = []
    for t, m, mt, (epoch, step) in zip(trainers, modules, metrics, starts):
        for cb in t.callbacks:
            cb.on_fit_end(t, m)
        m.eval()
        results.append(FitResult(t.epoch, t.global_step, t.global_step - step, time.perf_counter() - t0, epoch, mt))
    return results


def _epoch_end(
    trainers: Sequence[Trainer], modules: Sequence[GANModule], metrics: Sequence[dict[str, float]], seeds: list[int]
) -> None:
    """The epoch-end callbacks of the seeds that ran the epoch; on an error every seed saves its
    state at this epoch boundary."""
    for i in seeds:
        try:
            for cb in trainers[i].callbacks:
                cb.on_epoch_end(trainers[i], modules[i], metrics[i])
        except BaseException as error:
            for other, om in zip(trainers, modules):
                for cb in other.callbacks:
                    cb.on_exception(other, om, error)
            raise


def _run_epoch(
    trainers: Sequence[Trainer], batch: SeedBatchedGAN, sources: Sequence[BatchSource], seeds: list[int]
) -> dict[int, dict[str, float]]:
    """One epoch of each seed in ``seeds``, as ``Trainer._run_epoch`` runs one (each seed
    shuffles with its own generator and stops at its own last batch or step budget); returns
    and logs each one's mean losses. Seeds whose epoch is over sit out the remaining steps."""
    running = {i: iter(sources[i].epoch(trainers[i].generator)) for i in seeds}
    sums: dict[str, torch.Tensor] = {}
    batches = dict.fromkeys(seeds, 0)
    while running:
        step: list[Batch | None] = [None] * len(trainers)
        for i, it in list(running.items()):
            step[i] = next(it, None)
            if step[i] is None:
                del running[i]
        if not running:
            break
        out = batch.training_step(step)
        for k, v in out.items():  # a seed with no batch adds a loss of 0
            sums[k] = sums[k] + v if k in sums else v
        for i in list(running):
            t = trainers[i]
            batches[i] += 1
            t.global_step += 1
            if t.max_steps is not None and t.global_step >= t.max_steps:
                del running[i]
    return {i: _end_epoch(trainers[i], {k: float(v[i]) / batches[i] for k, v in sums.items()}) for i in seeds}


def _end_epoch(trainer: Trainer, losses: dict[str, float]) -> dict[str, float]:
    """Count and log one epoch of ``trainer``'s seed; its metrics."""
    trainer.epoch += 1
    metrics = {f"{trainer.log_prefix}{k}": v for k, v in losses.items()}
    if trainer.logger is not None:
        trainer.logger.log_metrics(metrics, step=trainer.epoch)
    return metrics
