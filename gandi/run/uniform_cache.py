"""An untrained sampler's results, computed once for every ``train.*`` setting.

``model=uniform`` does not read ``train.*``, so a sweep's uniform jobs for 10, 20, 35 and 50
episodes are one evaluation four times over. The first of them to get here evaluates and
stores its results under ``collect.cache_dir/<domain>/untrained_results/<key>.json``, keyed by
every other setting; the others, in this sweep or a later one, wait for it (a file lock, so
parallel jobs do not both evaluate) and read it back. Each still writes its own run folder, so
the report draws uniform across the episode axis as before. ``overwrite=true`` evaluates again.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf

from gandi.config.identity import untrained_fields
from gandi.core.io import atomic_write_json
from gandi.plan.experience import cache_key

OUTCOMES_KEY = "trial_rows"


def untrained_key(cfg: DictConfig) -> str:
    """The hash of the settings an untrained sampler's results depend on (``Identity.UNTRAINED``)."""
    kept = untrained_fields(cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True)))
    return cache_key(kept)


class SharedResults:
    """The stored results of one untrained-sampler evaluation (``path``), under a lock."""

    def __init__(self, cfg: DictConfig):
        self.path = (
            Path(cfg.collect.cache_dir).resolve()
            / str(cfg.domain.name)
            / "untrained_results"
            / f"{untrained_key(cfg)}.json"
        )
        self.fresh = bool(cfg.overwrite)

    @contextlib.contextmanager
    def locked(self) -> Iterator[SharedResults]:
        """Hold the lock of these results: another job of the same settings waits until they are stored."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path.with_suffix(".lock"), "w") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield self
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def load(self) -> dict[str, Any] | None:
        """The stored results, or None (none yet, or ``overwrite=true``: evaluate again)."""
        if self.fresh or not self.path.is_file():
            return None
        try:
            return json.loads(self.path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            return None  # a damaged file is evaluated again and replaced

    def store(self, results: dict[str, Any], outcomes: list[dict[str, Any]]) -> None:
        """Store the results and their per-trial rows (trials.csv's, ``gandi.plan.outcomes``)."""
        atomic_write_json(self.path, {**results, OUTCOMES_KEY: outcomes})

    @staticmethod
    def split(stored: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        """Stored results as (results, per-trial rows); results stored before the rows were kept have none."""
        results = dict(stored)
        return results, results.pop(OUTCOMES_KEY, [])
