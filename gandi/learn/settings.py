"""What training a sampler takes, as plain dataclasses (``gandi.config.settings`` builds them
from the composed config)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

from gandi.core.declare import Role, at_least, check, declared
from gandi.core.errors import ConfigError
from gandi.learn.options import ArchSettings, ModelOptions, OptimSettings, RatioSettings

_Options = TypeVar("_Options", bound=ModelOptions)


@dataclass(frozen=True)
class TrainSettings:
    """The GAN's training budget and bookkeeping (the ``train`` group, with the run's seed and
    device). The group's role is TRAINING; the keys that only schedule or log it declare theirs."""

    seed: int = 0
    device: str = "cpu"
    # planning domains: train on the first N collected episodes
    episodes: int | None = declared(None, range=at_least(1))
    batch_size: int = declared(32, range=at_least(1))
    max_epochs: int | None = declared(100, role=Role.SCHEDULE, range=at_least(1))
    max_steps: int | None = declared(None, role=Role.SCHEDULE, range=at_least(1))
    # epoch_XXX.pt stride; None: the final epoch only
    checkpoint_every: int | None = declared(None, role=Role.SCHEDULE, range=at_least(1))
    last_every_seconds: float = declared(10.0, role=Role.BOOKKEEPING, range=at_least(0))
    progress_every_seconds: float = declared(5.0, role=Role.BOOKKEEPING, range=at_least(0))
    figure_every: int = declared(10, role=Role.SCHEDULE, range=at_least(1))
    histograms: bool = declared(False, role=Role.SCHEDULE)
    histogram_every: int = declared(10, role=Role.SCHEDULE, range=at_least(1))

    def __post_init__(self) -> None:
        check(self, "train")
        if self.max_epochs is None and self.max_steps is None:
            raise ConfigError("train.max_epochs: null, and so is train.max_steps; set at least one (got null)")


@dataclass(frozen=True)
class LearnSettings:
    """Everything ``gandi.learn.fitting.train_sampler`` needs."""

    model: str  # a gandi.learn.registry entry
    arch: ArchSettings
    optim: OptimSettings
    train: TrainSettings = TrainSettings()
    importance: RatioSettings = RatioSettings()
    # the model's own settings (SIRSettings, CVAESettings), parsed from the model group's keys once
    # by its registry entry's ``options``; None: the model has none
    options: ModelOptions | None = None
    # what a resumed run must share with the run that wrote last.pt; None: these settings
    fingerprint: Mapping[str, str] | None = None

    def options_as(self, kind: type[_Options]) -> _Options:
        """The model's options as ``kind``, its defaults where the model has none (a TypeError for another kind)."""
        if self.options is None:
            return kind()
        if not isinstance(self.options, kind):
            raise TypeError(f"model={self.model} has {type(self.options).__name__}, not {kind.__name__}")
        return self.options

    def resume_fingerprint(self) -> dict[str, str]:
        if self.fingerprint is not None:
            return dict(self.fingerprint)
        return {"learn": repr(self)}
