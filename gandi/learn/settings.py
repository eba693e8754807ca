"""What training a sampler takes, as plain dataclasses (``gandi.config.settings`` builds them
from the composed config)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from gandi.learn.options import ArchConfig, GanOptim, RatioTraining


@dataclass(frozen=True)
class TrainSettings:
    """The GAN's training budget and bookkeeping (the ``train`` group, with the run's seed and device)."""

    seed: int = 0
    device: str = "cpu"
    episodes: int | None = None  # planning domains: train on the first N collected episodes
    batch_size: int = 32
    max_epochs: int | None = 100
    max_steps: int | None = None
    checkpoint_every: int | None = None  # epoch_XXX.pt stride; None: the final epoch only
    last_every_seconds: float = 10.0
    progress_every_seconds: float = 5.0
    figure_every: int = 10
    histograms: bool = False
    histogram_every: int = 10


@dataclass(frozen=True)
class LearnSettings:
    """Everything ``gandi.learn.fitting.train_sampler`` needs."""

    model: str  # a gandi.learn.registry entry
    arch: ArchConfig
    optim: GanOptim
    train: TrainSettings = TrainSettings()
    importance: RatioTraining = RatioTraining()
    options: Mapping[str, Any] = field(default_factory=dict)  # the model group's own keys (e.g. the CVAE's beta)
    # what a resumed run must share with the run that wrote last.pt; None: these settings
    fingerprint: Mapping[str, str] | None = None

    def resume_fingerprint(self) -> dict[str, str]:
        if self.fingerprint is not None:
            return dict(self.fingerprint)
        return {"learn": repr(self)}
