"""Shared fixtures: Hydra compose against the real conf/, runs into temporary folders."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from gandi.config.schema import register_schema
from gandi_tasks.seed_table_cache import CACHE_ENV

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(autouse=True, scope="session")
def _seed_tables_of_this_run(tmp_path_factory: pytest.TempPathFactory) -> None:
    """IK seed tables cached for this test run only (shared by the xdist workers and the CLI
    processes they start), so the tests build each table once and never read the user's."""
    os.environ[CACHE_ENV] = str(tmp_path_factory.getbasetemp().parent / "seed_tables")


@pytest.fixture
def compose_cfg() -> Callable[..., DictConfig]:
    """compose_cfg("model=gan", ...) -> the config Hydra would build for those overrides."""

    register_schema()

    def _compose(*overrides: str) -> DictConfig:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose("config", overrides=list(overrides))

    return _compose
