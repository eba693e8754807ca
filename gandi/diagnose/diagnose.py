"""The Hydra entry point of ``python -m gandi.diagnose`` (``gandi.diagnose.cli`` calls it). Hydra
names a run's log after this module, so it is ``diagnose.log`` beside ``gandi.main``'s ``main.log``."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from gandi.config.schema import register_schema
from gandi.diagnose.job import run
from gandi.run.cli import one_line_errors

register_schema()  # before Hydra composes: the presets name the schema


@hydra.main(version_base="1.3", config_path="pkg://gandi_conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))
