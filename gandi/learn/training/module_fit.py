"""The fit strategy of the models with a generator (the GANs, the CVAE, the flow): their module,
trained by the Trainer and checkpointed every epoch, then its generator as the sampler; with
``model.feasibility``, the feasibility classifier fit beforehand into ``checkpoints/feasibility.pt``.
A module with a likelihood (the flow) is fit on all but a held-out share of the target rows,
whose (weighted) negative log-likelihood is logged every epoch (``val/heldout_nll``), kept in
each epoch's checkpoint and in the run's ``training.heldout_nll``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import torch

from gandi.learn.classifiers.feasibility import fit_draws
from gandi.learn.generators.generator import GeneratorSampler
from gandi.learn.generators.weighted_draws import save_feasibility
from gandi.learn.options import Feasibility
from gandi.learn.settings import LearnSettings
from gandi.learn.training.callbacks import (
    EarlyStopping,
    GeneratorSpread,
    MetricHistory,
    ModelCheckpoint,
    ProgressLog,
    SampleFigures,
    WeightHistograms,
)
from gandi.learn.training.trainer import (
    Callback,
    FitResult,
    GeneratorModule,
    ShuffledBatches,
    Trainer,
    TrainModule,
    seed_everything,
)
from gandi.learn.training_job import Targets, TrainedSampler, TrainingJob
from gandi.plan.data import ActionScaler, ContextScaler

# (settings, action dim, context shape) -> the module to train, its initial weights drawn from
# torch's global generator, which training seeds just before
ModuleBuilder = Callable[[LearnSettings, int, tuple[int, ...]], TrainModule]
# (trained module, action box, context scaler, device) -> the sampler it plans as
SamplerMaker = Callable[[TrainModule, ActionScaler, ContextScaler, str], Any]
HELD_OUT_NLL = "val/heldout_nll"


def held_out_split(
    rows: tuple[torch.Tensor, ...], share: float, seed: int
) -> tuple[tuple[torch.Tensor, ...], tuple[torch.Tensor, ...]]:
    """(training rows, held-out rows): whole contexts held out, drawn by ``seed``, until they
    hold about ``share`` of the rows, so that rows of one search state or episode stay together."""
    contexts = rows[1].reshape(len(rows[1]), -1)
    groups = torch.unique(contexts, dim=0, return_inverse=True)[1] if contexts.shape[1] else torch.arange(len(contexts))
    order = torch.randperm(int(groups.max()) + 1, generator=torch.Generator().manual_seed(seed))
    sizes = torch.bincount(groups)[order]
    held_groups = order[: int(torch.searchsorted(torch.cumsum(sizes, 0), share * len(groups))) + 1]
    held = torch.isin(groups, held_groups.to(groups.device))
    if held.all():  # a single context: nothing would be left to train on
        held = torch.zeros_like(held)
        held[torch.randperm(len(held), generator=torch.Generator().manual_seed(seed))[: int(share * len(held))]] = True
    return tuple(t[~held] for t in rows), tuple(t[held] for t in rows)


def generator_sampler(module: TrainModule, scaler: ActionScaler, context_scaler: ContextScaler, device: str) -> Any:
    """A GAN's or CVAE's: its generator net fed noise (``GeneratorSampler``)."""
    return GeneratorSampler(cast(GeneratorModule, module).sampling_generator, scaler, context_scaler, device)


def health_contexts(contexts: torch.Tensor, count: int = 8) -> torch.Tensor:
    """``count`` training contexts spread evenly over the rows (distinct where the data has them),
    at which ``GeneratorSpread`` measures the sampler's spread."""
    if contexts[0].numel() == 0:  # no context (the toy): one empty row
        return contexts[:1]
    unique = torch.unique(contexts, dim=0)
    pick = torch.linspace(0, len(unique) - 1, min(count, len(unique))).round().long()
    return unique[pick]


@dataclass(frozen=True)
class TrainModuleFit:
    """Train the module ``build_module`` makes on the targets."""

    build_module: ModuleBuilder
    checkpoint: None = None  # it checkpoints every epoch
    # (the share of the target rows held out for the module's likelihood, the epochs without a
    # better one before training stops, or None); None: no held-out rows (the GANs)
    held_out: Callable[[LearnSettings], tuple[float, int | None]] | None = None
    as_sampler: SamplerMaker = generator_sampler  # what the trained module plans as

    def check_networks(self, settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> None:
        self.build_module(settings, action_dim, context_shape)

    def prepare(self, targets: Targets) -> TrainingJob:
        """The module (its initial weights depend on the seed only), its callbacks and its trainer."""
        request, rows = targets.request, targets.rows
        settings, scaler, logger = request.settings, request.scaler, request.logger
        name, tcfg = settings.model, settings.train
        options = settings.options
        if isinstance(options, Feasibility) and options.feasibility:  # refit on a resume too: it is deterministic
            save_feasibility(request.checkpoint_dir, fit_draws(targets))
        seed_everything(tcfg.seed)
        module = self.build_module(settings, scaler.dim, tuple(request.data.context_shape))
        val, history = None, None
        callbacks: list[Callback] = []  # these first: their state is in the epoch's last.pt, and a stop is final
        if self.held_out is not None:
            share, patience = self.held_out(settings)
            rows, val = held_out_split(rows, share, tcfg.seed)
            history = MetricHistory(HELD_OUT_NLL)
            callbacks.append(history)
            if patience is not None:
                callbacks.append(EarlyStopping(HELD_OUT_NLL, patience, restore_best=False))
        callbacks += [
            ModelCheckpoint(
                request.checkpoint_dir,
                every_n_epochs=tcfg.checkpoint_every,
                meta=targets.meta,
                last_every_seconds=tcfg.last_every_seconds,
            ),
            ProgressLog(f"{name} seed {tcfg.seed}", tcfg.progress_every_seconds),
        ]
        spread = GeneratorSpread(health_contexts(rows[1]), rows[0].std(dim=0), tcfg.figure_every, logger)
        callbacks.append(spread)
        if logger is not None:
            targets_np = scaler.from_unit(rows[0].cpu().numpy())
            shown = slice(0, min(1000, len(rows[0])))

            def draw(m: TrainModule):
                from gandi.core.plots import sample_scatter  # matplotlib: imported by runs that draw only

                # the figure's noise is its own, so drawing does not change training
                noise = torch.Generator().manual_seed(0)
                generated = scaler.from_unit(cast(GeneratorModule, m).sample(rows[1][shown], noise).cpu().numpy())
                return sample_scatter(
                    targets_np[shown], generated, f"{name}: generated vs target", scaler.low, scaler.high
                )

            callbacks.append(SampleFigures(logger, "samples/generated_vs_target", tcfg.figure_every, draw))
            if tcfg.histograms:
                callbacks.append(WeightHistograms(logger, tcfg.histogram_every))
        trainer = Trainer(
            max_epochs=tcfg.max_epochs,
            max_steps=tcfg.max_steps,
            seed=tcfg.seed,
            callbacks=callbacks,
            logger=logger,
            device=tcfg.device,
            fingerprint=settings.resume_fingerprint(),
        )
        return TrainingJob(
            request,
            module,
            trainer,
            ShuffledBatches(rows, tcfg.batch_size),
            spread,
            targets.context_scaler,
            targets.inputs.info,
            targets.inputs.ratio,
            self.as_sampler,
            val,
            history,
        )


def finish_training(job: TrainingJob, result: FitResult) -> TrainedSampler:
    """The trained module's generator as the sampler, and the training's numbers in its info."""
    job.info.update(
        epochs=result.epochs,
        generator_steps=result.steps,
        train_seconds=round(result.seconds, 3),
        resumed_from_epoch=result.resumed_from_epoch,
        steps_per_second=round(result.steps_run / max(result.seconds, 1e-9), 1),
        spread_share=[round(v, 3) for v in job.spread.last or []],
    )
    device = job.request.settings.train.device
    if job.held_out_nll is not None:
        job.info["heldout_nll"] = [round(v, 4) for v in job.held_out_nll.values]
        job.info["n_heldout"] = int(len(job.val[0])) if job.val is not None else 0
    sampler = job.as_sampler(job.module, job.request.scaler, job.context_scaler, device)
    return TrainedSampler(sampler, job.info, job.ratio)
