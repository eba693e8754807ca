"""Entry point: ``python -m gandi.main [overrides]`` (Hydra). Thin: the job itself, stage by
stage, is ``gandi.run.job``."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from gandi.config.schema import register_schema
from gandi.run.cli import launch, one_line_errors


def objective(results: dict[str, Any]) -> float | None:
    """The value a sweeper gets from a job: its success rate (the toy: its distance to p), the
    mean over the seeds of a ``train.seeds`` job."""
    runs = list(results["seeds"].values()) if "seeds" in results else [results]
    values = [r.get("distance_to_p", r.get("success_rate")) for r in runs]
    if any(v is None for v in values):
        return None
    return float(sum(cast(list[float], values)) / len(values))


register_schema()  # before Hydra composes: the presets name the schema


@hydra.main(version_base="1.3", config_path="pkg://gandi_conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> float | None:
    from gandi.run.checks import check_config

    check_config(cfg)  # bad input is refused before torch loads
    from gandi.run.job import run  # torch: not imported to print --help or to refuse bad input

    return objective(run(cfg, Path(HydraConfig.get().runtime.output_dir)))


def cli() -> None:
    """The ``gandi`` console script, as ``python -m gandi.main``."""
    launch(lambda: main)


if __name__ == "__main__":
    cli()
