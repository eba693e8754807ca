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
import logging
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from gandi.config.identity import untrained_fields
from gandi.config.settings import RunSettings
from gandi.core.io import atomic_write_json
from gandi.core.progress import timed
from gandi.learn.training_job import TrainedSampler
from gandi.plan.experience import cache_key
from gandi.run.experiment import Experiment

log = logging.getLogger("gandi")

OUTCOMES_KEY = "trial_rows"


# (the sampler, the run's stage_seconds) -> None: a run's evaluation stage
Evaluate = Callable[[TrainedSampler | None, dict[str, float]], None]


def timed_evaluation(experiment: Experiment) -> Evaluate:
    """The experiment's own evaluation, timed."""

    def evaluate(trained: TrainedSampler | None, stage_seconds: dict[str, float]) -> None:
        with timed(stage_seconds, "evaluation"):
            experiment.evaluation(trained)

    return evaluate


class SharedEvaluation:
    """An untrained sampler's evaluation: the experiment's, run by the first run of these
    settings and read back by the others (the module's docstring)."""

    def __init__(self, settings: RunSettings, experiment: Experiment, provenance: dict[str, Any]):
        self.settings, self.experiment, self.provenance = settings, experiment, provenance
        self.shared = SharedResults(settings)

    def __call__(self, trained: TrainedSampler | None, stage_seconds: dict[str, float]) -> None:
        experiment, shared = self.experiment, self.shared
        with shared.locked():
            stored = shared.load()
            if stored is None:
                timed_evaluation(experiment)(trained, stage_seconds)
                shared.store(
                    {**experiment.out, "stage_seconds": stage_seconds, "provenance": self.provenance},
                    experiment.outcomes,
                )
                return
        log.info(
            "model=%s: these settings were evaluated already, whatever train.*; results from %s",
            self.settings.model,
            shared.path,
        )
        stored, experiment.outcomes = shared.split(stored)
        experiment.out.update(stored, episodes=self.settings.episodes, shared_results=str(shared.path))
        stage_seconds.clear()  # nothing ran here


def untrained_key(plain: Mapping[str, Any]) -> str:
    """The hash of the settings an untrained sampler's results depend on (``Identity.UNTRAINED``)."""
    return cache_key(untrained_fields(plain))


class SharedResults:
    """The stored results of one untrained-sampler evaluation (``path``), under a lock."""

    def __init__(self, settings: RunSettings):
        self.path = (
            Path(settings.collect.cache_dir).resolve()
            / settings.domain_name
            / "untrained_results"
            / f"{untrained_key(settings.resolved)}.json"
        )
        self.fresh = settings.overwrite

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
