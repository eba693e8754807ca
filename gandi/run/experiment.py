"""A domain's experiment: what the toy and the planning domains do at the stages of a job
(``gandi.run.job``), which calls them in order. An experiment collects its experience, and
then, given the sampler the job trained on it, selects its weights and evaluates them, adding
to its ``out`` (the run's results) as it goes."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from gandi.config.settings import RunSettings
from gandi.learn.fitting import check_networks
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training_job import TrainedSampler, TrainingRequest
from gandi.plan.domains import build_domain, domain_spec


class Experiment(Protocol):
    out: dict[str, Any]  # the run's results so far
    # whether an untrained sampler's run collects and prepares it too (the toy measures its uniform
    # sampler on the box of its experience; planning evaluates the domain's own uninformed sampler)
    learns_untrained: bool
    selects: bool  # whether it chooses among a trained model's weights (planning: yes; the toy: no)
    eval_keys: frozenset[str]  # the eval.* keys it reads (the others get a warning when set)
    # its evaluation's per-trial rows, trials.csv (gandi.plan.outcomes); the toy has none
    outcomes: list[dict[str, Any]]

    def collect(self) -> TrainingRequest | None:
        """Its experience, as the request for a sampler trained on it (None: nothing to train)."""
        ...

    def selection(self, trained: TrainedSampler | None) -> None:
        """Choose the weights to evaluate."""
        ...

    def evaluation(self, trained: TrainedSampler | None) -> None:
        """Measure the chosen sampler (``trained``; None: the uniform sampler)."""
        ...

    def close(self) -> None: ...


# (workdir, logger) -> the experiment of one run, its domain built already
ExperimentFactory = Callable[[Path, TensorBoardLogger], Experiment]


def _toy(run: RunSettings, domain: Any) -> ExperimentFactory:
    from gandi.run.toy import ToyExperiment

    return functools.partial(ToyExperiment, run, domain)


def _planning(run: RunSettings, domain: Any) -> ExperimentFactory:
    from gandi.run.planning import PlanningExperiment

    return functools.partial(PlanningExperiment, run, domain)


def experiment_factory(run: RunSettings) -> ExperimentFactory:
    """The experiment of ``run``'s domain, with the domain built (and so its settings checked)
    and the model's networks built for it once, before the run writes anything."""
    domain = build_domain(run.domain)
    make = _planning if domain_spec(run.domain_name).planned else _toy
    check_networks(run.learn, domain)
    return make(run, domain)
