"""Shared fixtures: Hydra compose against the real conf/, runs into temporary folders."""

from __future__ import annotations

import json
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


# Each test file's seconds in the last recorded run (``--record-durations``). The longest files
# start first, so that with ``-n auto --dist loadfile`` the other worker runs the short files
# beside them instead of waiting for them at the end.
DURATIONS = ROOT / "tests" / "durations.json"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--record-durations", action="store_true", help=f"write each test file's seconds to {DURATIONS.name}"
    )


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    seconds = json.loads(DURATIONS.read_text()) if DURATIONS.is_file() else {}
    items.sort(key=lambda item: -seconds.get(_file(item.nodeid), 0.0))  # stable: the rest keep their order


_file_seconds: dict[str, float] = {}


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    _file_seconds[_file(report.nodeid)] = _file_seconds.get(_file(report.nodeid), 0.0) + report.duration


def pytest_sessionfinish(session: pytest.Session) -> None:
    if session.config.getoption("--record-durations") and not hasattr(session.config, "workerinput"):
        ranked = sorted(_file_seconds.items(), key=lambda item: -item[1])
        DURATIONS.write_text(json.dumps({f: round(s, 1) for f, s in ranked}, indent=1) + "\n")


def _file(nodeid: str) -> str:
    return nodeid.split("::")[0]
