"""TensorBoard logging: scalars, hparams, figures and histograms in one event folder."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.tensorboard import SummaryWriter
from torch.utils.tensorboard.summary import hparams

FLUSH_SECONDS = 5


class TensorBoardLogger:
    """A thin wrapper over ``SummaryWriter`` that keeps everything under one ``log_dir``."""

    def __init__(self, log_dir: str | Path, enabled_histograms: bool = True):
        self.log_dir = Path(log_dir)
        # a Ctrl-C inside the writer's queue can lose its wake-up, and closing then waits out
        # the flush interval (120 s by default): keep it short
        self.writer = SummaryWriter(log_dir=str(self.log_dir), flush_secs=FLUSH_SECONDS)
        self.histograms = enabled_histograms

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        for k, v in metrics.items():
            self.writer.add_scalar(k, v, global_step=step)

    def log_figure(self, tag: str, figure: Any, step: int) -> None:
        self.writer.add_figure(tag, figure, global_step=step, close=True)

    def log_histogram(self, tag: str, values: torch.Tensor | np.ndarray, step: int) -> None:
        if self.histograms:
            self.writer.add_histogram(tag, values, global_step=step)

    def log_hparams(self, params: Mapping[str, Any], metrics: Mapping[str, float]) -> None:
        """Write hparams into this run's own event file (not a sub-run), with final metrics."""
        clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in params.items()}
        exp, ssi, sei = hparams(clean, dict(metrics))
        fw = self.writer._get_file_writer()
        for summary in (exp, ssi, sei):
            fw.add_summary(summary)
        self.log_metrics(metrics, step=0)

    def close(self) -> None:
        self.writer.flush()
        self.writer.close()
