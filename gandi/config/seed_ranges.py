"""Which instance seeds a run uses, in one place: the ranges' starts (training from
``collect.seed_start``, selection from ``eval.select_seed_start``, evaluation from
``eval.seed_start``: held-out by default, the final range where a claim is settled once; the
rules in docs/usage.md), each training seed's own collection range, and the check that
training, selection and evaluation never share an instance."""

from __future__ import annotations

from typing import Protocol, cast

from gandi.core.errors import ConfigError

HELD_OUT_RANGE_START = 1_000_000  # eval.seed_start's default (development and replicates also look from 5,000,000)
SELECTION_RANGE_START = 2_000_000  # eval.select_seed_start's default
FINAL_RANGE_START = 8_000_000  # a claim settled once, under a committed rule (rule_commit)


def first_episode_seed(seed_start: int, run_seed: int, seed_stride: int | None, shared: bool) -> int:
    """The first instance seed of ``run_seed``'s episodes: ``seed_start`` when every seed shares
    them (``seed_stride`` unused), else its own range's start."""
    return seed_start if shared else seed_start + run_seed * int(cast(int, seed_stride))


def collection_end(seed_start: int, run_seed: int, seed_stride: int, shared: bool) -> int | None:
    """The end of ``run_seed``'s collection range (None: unbounded, the shared convention)."""
    return None if shared else first_episode_seed(seed_start, run_seed, seed_stride, shared) + seed_stride


class EvaluationSeeds(Protocol):
    """The seeds of selection and evaluation (``gandi.config.groups.EvalSettings``)."""

    @property
    def select_seed_start(self) -> int: ...
    @property
    def select_trials(self) -> int: ...
    @property
    def seed_start(self) -> int: ...
    @property
    def repetitions(self) -> int: ...


def check_seed_ranges(collect_seed_start: int, evaluation: EvaluationSeeds, training_end: int) -> None:
    """Training [collect.seed_start, training_end), selection and final evaluation seeds must not meet."""
    e = evaluation
    ranges = {
        "collect.seed_start": (collect_seed_start, training_end),
        "eval.select_seed_start": (e.select_seed_start, e.select_seed_start + e.select_trials),
        "eval.seed_start": (e.seed_start, e.seed_start + e.repetitions),
    }
    names = list(ranges)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (a0, a1), (b0, b1) = ranges[a], ranges[b]
            if a0 < b1 and b0 < a1:
                raise ConfigError(
                    f"{b}: its instance seeds overlap {a}'s; training, selection and evaluation "
                    f"instances must be disjoint (got [{b0}, {b1}) against [{a0}, {a1}))"
                )
