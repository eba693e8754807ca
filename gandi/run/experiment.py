"""An experiment (the toy's, the planning domains') is a generator: it runs its stages and,
where it needs a trained sampler, yields a ``TrainingRequest`` and is sent the
``TrainedSampler`` back; its return value is the run's results.

Asking rather than calling ``train_sampler`` lets one job hold several seeds
(``train.seeds``): every seed's experiment runs up to its request, the requests train together
(``gandi.learn.fitting.train_samplers``, one batch where the models allow), and then each experiment
goes on to selection and evaluation. One seed alone runs exactly as before.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator, Sequence
from typing import Any

from gandi.learn.fitting import TrainedSampler, TrainingRequest, train_samplers

Experiment = Generator[TrainingRequest, TrainedSampler, dict[str, Any]]


def run_experiments(experiments: Sequence[Experiment]) -> Iterator[tuple[int, dict[str, Any]]]:
    """(index, results) of every experiment, as each finishes. Each may yield one training
    request; those are trained together, then the experiments finish one after another."""
    requests: dict[int, TrainingRequest] = {}
    for i, experiment in enumerate(experiments):
        try:
            requests[i] = next(experiment)
        except StopIteration as done:  # nothing to train (the uniform sampler, stage=collect)
            yield i, done.value
    trained = train_samplers(list(requests.values()))
    for i, sampler in zip(requests, trained):
        try:
            experiments[i].send(sampler)
        except StopIteration as done:
            yield i, done.value
        else:
            raise RuntimeError("an experiment asked for a second trained sampler")
