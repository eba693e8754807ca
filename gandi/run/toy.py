"""The toy Gaussian-mixture experiment: learn p from n_p samples of p and n_q samples of q,
then measure the sampler against fresh samples of p (and the ratio against the true p/q)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from gandi.config.groups import EvalSettings
from gandi.config.settings import RunSettings
from gandi.core.plots import sample_scatter
from gandi.core.rng import Streams
from gandi.evaluate.metrics import energy_distance, mmd_rbf, ratio_nmse
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training_job import TrainedSampler, TrainingRequest
from gandi.plan.data import ActionScaler, LabelledActions
from gandi_tasks.toy_gmm import ToyGMM

W_ERROR_METRIC = "nmse: E_q[(w_hat - w)^2] / E_q[w^2] on fresh q samples, w_hat clipped at 0"


def summary_table(model: str, metrics: dict[str, Any]) -> str:
    """The toy's numbers at the end of a run, as planning runs print theirs."""
    columns = ("distance_to_p", "distance_floor", "mmd_to_p", "off_mode_fraction", "w_error")
    header = f"{'sampler':16s} " + " ".join(f"{c:>17s}" for c in columns)
    cells = ("-" if metrics[c] is None else f"{metrics[c]:.4f}" for c in columns)
    return header + "\n" + f"{model:16s} " + " ".join(f"{c:>17s}" for c in cells)


class ToyExperiment:
    """The toy's stages for ``gandi.run.job``: its experience is drawn, not searched for, and
    there are no epochs to choose among."""

    learns_untrained = True
    selects = False
    eval_keys = EvalSettings.TOY_KEYS

    def __init__(self, run: RunSettings, domain: ToyGMM, workdir: Path, logger: TensorBoardLogger):
        self.run, self.domain, self.workdir, self.logger = run, domain, workdir, logger
        self.scaler = ActionScaler(domain.action_low, domain.action_high)
        self.out: dict[str, Any] = {"n_p": domain.n_p, "n_q": domain.n_q, "episodes": None}
        self.outcomes: list[dict[str, Any]] = []  # no planning trials

    def collect(self) -> TrainingRequest:
        on, off = self.domain.sample_experience(Streams(self.run.seed).toy_experience())
        data = LabelledActions.without_context(on, off)
        return TrainingRequest(self.run.learn, data, self.scaler, self.workdir, self.logger)

    def selection(self, trained: TrainedSampler | None) -> None:
        pass

    def evaluation(self, trained: TrainedSampler | None) -> None:
        run, domain, scaler = self.run, self.domain, self.scaler
        assert trained is not None, "the toy trains every model, the uniform sampler included"
        rng = Streams(run.seed).toy_evaluation()
        n, bandwidth = run.eval.n_samples, run.eval.mmd_bandwidth
        generated = trained.sampler.sample(np.zeros(0), n, rng)
        fresh_p, other_p = domain.p.sample(n, rng), domain.p.sample(n, rng)
        metrics: dict[str, Any] = {
            "distance_to_p": energy_distance(generated, fresh_p),
            "distance_metric": "energy_distance",
            # two independent samples of p: the smallest distance n samples can show
            "distance_floor": energy_distance(other_p, fresh_p),
            # a fine-scale second opinion: Gaussian-kernel MMD at the bandwidth of p's components
            "mmd_to_p": mmd_rbf(generated, fresh_p, bandwidth),
            "mmd_metric": f"mmd_rbf(bandwidth={bandwidth})",
            "off_mode_fraction": domain.off_mode_fraction(generated),
            "w_error": None,
            "w_error_metric": None,
        }
        if trained.ratio is not None:
            held_q = domain.q.sample(run.eval.ratio_points, rng)
            w_hat = (
                trained.ratio.weights(
                    torch.as_tensor(scaler.to_unit(held_q), dtype=torch.float32, device=run.device),
                    torch.zeros(len(held_q), 0, device=run.device),
                )
                .cpu()
                .numpy()
            )
            metrics["w_error"] = ratio_nmse(w_hat, domain.true_ratio(held_q))
            metrics["w_error_metric"] = W_ERROR_METRIC
        self.logger.log_figure(
            "samples/final_vs_fresh_p",
            sample_scatter(fresh_p[:1000], generated[:1000], f"{run.model} vs fresh p", scaler.low, scaler.high),
            step=int(trained.info.get("epochs", 0)),
        )
        self.out.update(metrics)
        print(summary_table(run.model, metrics), flush=True)

    def close(self) -> None:
        pass
