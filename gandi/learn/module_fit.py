"""The fit strategy of the models with a generator (the GANs, the CVAE): their module, trained
by the Trainer and checkpointed every epoch, then its generator as the sampler; with
``model.feasibility``, the feasibility classifier fit beforehand into ``checkpoints/feasibility.pt``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import torch

from gandi.learn.callbacks import GeneratorSpread, ModelCheckpoint, ProgressLog, SampleFigures, WeightHistograms
from gandi.learn.feasibility import fit_draws
from gandi.learn.generator import GeneratorSampler
from gandi.learn.settings import LearnSettings
from gandi.learn.trainer import FitResult, GeneratorModule, ShuffledBatches, Trainer, TrainModule, seed_everything
from gandi.learn.training_job import Targets, TrainedSampler, TrainingJob
from gandi.learn.weighted_draws import save_feasibility

# (settings, action dim, context shape) -> the module to train, its initial weights drawn from
# torch's global generator, which training seeds just before
ModuleBuilder = Callable[[LearnSettings, int, tuple[int, ...]], TrainModule]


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

    def check_networks(self, settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> None:
        self.build_module(settings, action_dim, context_shape)

    def prepare(self, targets: Targets) -> TrainingJob:
        """The module (its initial weights depend on the seed only), its callbacks and its trainer."""
        request, rows = targets.request, targets.rows
        settings, scaler, logger = request.settings, request.scaler, request.logger
        name, tcfg = settings.model, settings.train
        if getattr(settings.options, "feasibility", False):  # refit on a resume too: it is deterministic
            save_feasibility(request.checkpoint_dir, fit_draws(targets))
        seed_everything(tcfg.seed)
        module = self.build_module(settings, scaler.dim, tuple(request.data.context_shape))
        callbacks = [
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
    sampler = GeneratorSampler(
        cast(GeneratorModule, job.module).sampling_generator,
        job.request.scaler,
        job.context_scaler,
        job.request.settings.train.device,
    )
    return TrainedSampler(sampler, job.info, job.ratio)
