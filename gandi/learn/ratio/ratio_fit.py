"""The fit strategy of ``model=sir``: its ratio net, fit with its targets, is the model. It is
saved with the action box and the context scaling it scores in as the run's one checkpoint
(``checkpoints/sir.pt``), with the temperature ``model.target_ess`` calibrates and, with
``model.feasibility``, the feasibility classifier fit on every draw (``gandi.learn.classifiers.feasibility``)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import torch

from gandi.core.rng import Streams
from gandi.learn.classifiers.feasibility import classifier_entry, fit_classifier, fit_draws
from gandi.learn.options import SIRSettings
from gandi.learn.ratio.resampling import SIR_CHECKPOINT, SIR_FORMAT, RatioScorer, sir_sampler
from gandi.learn.ratio.sharpness import calibrated_temperature, candidate_weights, ess_share
from gandi.learn.settings import LearnSettings
from gandi.learn.training.checkpoint import save_checkpoint
from gandi.learn.training_data import TargetInputs
from gandi.learn.training_job import Targets, TrainedSampler
from gandi.plan.data import ContextScaler
from gandi.plan.samplers import UniformSampler

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RatioFit:
    """Save the fitted ratio as the model's checkpoint; nothing is left to train."""

    checkpoint: str = SIR_CHECKPOINT

    def check_networks(self, settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> None:
        pass  # its one net is the ratio's, which every trained model's check builds

    def prepare(self, targets: Targets) -> TrainedSampler:
        request, inputs = targets.request, targets.inputs
        settings, scaler = request.settings, request.scaler
        assert inputs.ratio is not None, "the model's targets fit the ratio"
        sir = settings.options_as(SIRSettings)
        temperature = sharpen(inputs, sir, settings.train.seed)
        feasibility = fit_draws(targets) if sir.feasibility else None
        reach = None
        if request.base_tries is not None:
            tries = request.base_tries
            reach, inputs.info["base_reach"] = fit_classifier(
                tries.draws,
                tries.scaler,
                ContextScaler.fit(tries.draws.contexts),
                settings,
                request.logger,
                "base_reach",
            )
        save_checkpoint(
            request.checkpoint_dir / self.checkpoint,
            {
                "module": inputs.ratio.state_dict(),
                "spec": inputs.ratio.net.spec.to_dict(),
                "meta": targets.meta,
                "temperature": temperature,
                "feasibility": None if feasibility is None else classifier_entry(feasibility),
                "base_reach": None if reach is None else classifier_entry(reach),
            },
            SIR_FORMAT,
        )
        inputs.info.update(epochs=0, generator_steps=0, train_seconds=0.0)
        scorer = RatioScorer(
            inputs.ratio, scaler, targets.context_scaler, settings.train.device, temperature, feasibility, reach
        )
        return TrainedSampler(sir_sampler(scorer, sir, UniformSampler(scaler)), inputs.info, inputs.ratio)


def sharpen(inputs: TargetInputs, sir: SIRSettings, seed: int) -> float | None:
    """The ratio's mean effective share of a node's M·k uniform candidates (k = 3, the paper's)
    into the run's info, and with ``model.target_ess`` the temperature that brings it there."""
    assert inputs.ratio is not None, "the model's targets fit the ratio"
    on, off = inputs.ratio_inputs()
    contexts = torch.cat([on[1], off[1]])
    weights = candidate_weights(inputs.ratio, contexts, 3 * sir.candidates, Streams(seed).calibration())
    inputs.info["candidate_ess_share"] = round(ess_share(weights), 4)
    if sir.target_ess is None:
        return None
    temperature = calibrated_temperature(weights, sir.target_ess)
    inputs.info["fitted_temperature"] = temperature
    log.info(
        "sir: candidates' effective share %.3f at temperature 1; temperature %.3g for model.target_ess=%g",
        inputs.info["candidate_ess_share"],
        temperature,
        sir.target_ess,
    )
    return temperature
