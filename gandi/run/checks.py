"""What a job checks of its config before it loads torch or writes anything, in one function:
``gandi.main`` calls it before it imports ``gandi.run.job`` (so that bad input is refused at
once), and ``gandi.run.job.run`` calls it first too."""

from __future__ import annotations

from omegaconf import DictConfig

from gandi.config.settings import RunSettings
from gandi.config.validation import validate


def check_config(cfg: DictConfig) -> None:
    """Raise ConfigError naming the first bad key: the config's own checks
    (``gandi.config.validation.validate``), then its settings as a run reads them (the model's
    options among them; a ``train.seeds`` job's seeds differ in ``seed`` alone)."""
    validate(cfg)
    RunSettings.from_config(cfg)
