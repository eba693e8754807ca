"""What a setting is for, declared once beside it: its role, its range, and when it was added.

Every key of the config has a ``Role``, declared in its field's metadata (``declared(...)``) or
inherited from the field that holds it (a config group declares the role of all its keys at
once, and a key of it may declare its own). The role says which of a run's identities the key
is part of (``ROLE_IDENTITIES``): whether changing it makes another run, another training, other
experience, other instances or other uniform-sampler results. ``gandi.config.identity`` derives
every fingerprint and cache key from these declarations alone.

A number's range (``Range``), or a name's choices, is declared the same way and checked in one
place, ``check``: for a config by ``gandi.config.inputs`` before anything is written, for a
settings dataclass built by hand by its ``__post_init__``.

A key removed from the schema is declared ``Removed`` (``gandi.config.declarations.REMOVED``),
so that configs read back from run folders that carry it still compare. A key added after runs
and caches existed declares ``Added``: the value that reproduces what runs did before it
(``absent``; configs read back without the key read as this), and the cache keys made before it
(``omitted_from``), which leave it out while it holds that value, so those caches stay valid.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gandi.core.errors import ConfigError

ROLE = "gandi.role"
ADDED = "gandi.added"
RANGE = "gandi.range"
CHOICES = "gandi.choices"


class Identity(str, enum.Enum):
    """What a run is compared by, or a cache keyed by."""

    RUN = "run"  # a finished run in a folder is this run (gandi.run.resume)
    TRAINING = "training"  # last.pt resumes under these settings (the trainer's fingerprint)
    EXPERIENCE = "experience"  # uniform-sampler episodes (gandi.plan.experience.ExperienceCache)
    INSTANCES = "instances"  # problem instances (gandi.plan.instances)
    UNTRAINED = "untrained"  # an untrained sampler's evaluation (gandi.run.uniform_cache)


CACHES = frozenset({Identity.EXPERIENCE, Identity.INSTANCES, Identity.UNTRAINED})
# what a sampler key added later leaves at its old value (``Added.omitted_from``): the trainer's
# fingerprints and the uniform results made before it, which it does not change
SAMPLER_FINGERPRINTS = frozenset({Identity.TRAINING, Identity.UNTRAINED})


class Role(str, enum.Enum):
    """What a key changes. Each member's comment says which keys have it."""

    PROBLEM = "problem"  # the instances: a domain's problem keys
    SEARCH = (
        "search"  # the uniform searches on them: the domain's budget and context (and train_epochs, keyed with them)
    )
    PLANNER = "planner"  # the planner group: experience and evaluation, not the trainer's fingerprint
    SAMPLER = "sampler"  # the learned sampler and its training: model, arch, optim, the seed, the domain's sampler keys
    TRAINING = "training"  # the training data and its batches: train.episodes, train.batch_size
    SCHEDULE = "schedule"  # how long training runs and what it checkpoints; where caches live
    EVALUATION = "evaluation"  # selection and evaluation, the stage, the device, how collection runs
    EPISODES = "episodes"  # which episodes a seed learns from: only through the first seed they decide
    BOOKKEEPING = "bookkeeping"  # how a run is carried out or logged, never what it computes


_ALL = frozenset(Identity)
ROLE_IDENTITIES: Mapping[Role, frozenset[Identity]] = {
    Role.PROBLEM: _ALL,
    Role.SEARCH: _ALL - {Identity.INSTANCES},
    Role.PLANNER: frozenset({Identity.RUN, Identity.EXPERIENCE, Identity.UNTRAINED}),
    Role.SAMPLER: frozenset({Identity.RUN, Identity.TRAINING, Identity.UNTRAINED}),
    Role.TRAINING: frozenset({Identity.RUN, Identity.TRAINING}),
    Role.SCHEDULE: frozenset({Identity.RUN}),
    Role.EVALUATION: frozenset({Identity.RUN, Identity.UNTRAINED}),
    Role.EPISODES: frozenset(),
    Role.BOOKKEEPING: frozenset(),
}


@dataclass(frozen=True)
class Added:
    """A key added after runs and caches existed (``since``: the date, for the reader)."""

    since: str
    absent: Any = None  # what the behaviour was before the key: configs without it read as this
    # the cache keys made before it, which leave it out while it is ``absent``; None: every cache when
    # ``absent`` is null, none otherwise
    omitted_from: frozenset[Identity] | None = None
    # a sibling key whose value this one qualifies (planner.budget.clock qualifies seconds): while
    # that sibling is null, the keys of ``omitted_from`` leave this one out whatever its value
    qualifies: str | None = None

    def left_out(self, identity: Identity, value: Any, siblings: Mapping[str, Any]) -> bool:
        """Whether a cache key of ``identity`` leaves the key out at ``value``, beside ``siblings``."""
        if not self.omitted(identity):
            return False
        return value == self.absent or (self.qualifies is not None and siblings.get(self.qualifies) is None)

    def omitted(self, identity: Identity) -> bool:
        if self.omitted_from is None:
            return self.absent is None and identity in CACHES
        return identity in self.omitted_from


@dataclass(frozen=True)
class Removed:
    """A key that runs before ``since`` wrote and the schema no longer has: configs read back
    drop it (``instead`` says what carries its meaning now, for the reader)."""

    since: str
    instead: str


@dataclass(frozen=True)
class Range:
    """The values a number may take (a list's every element); null passes where the type allows it."""

    low: float | None = None
    low_open: bool = False  # > low rather than >= low
    high: float | None = None
    high_open: bool = False  # < high rather than <= high

    def holds(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return self.high is None or not (value > self.high or (self.high_open and value == self.high))

    def __str__(self) -> str:
        if self.high is None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.low is None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"


def at_least(low: float) -> Range:
    return Range(low)


def above(low: float) -> Range:
    return Range(low, low_open=True)


def metadata(
    role: Role | None = None,
    added: Added | None = None,
    range: Range | None = None,
    choices: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """A field's metadata declaring its role, its range or its choices and, for a key added later, ``added``."""
    out: dict[str, Any] = {}
    if role is not None:
        out[ROLE] = role
    if added is not None:
        out[ADDED] = added
    if range is not None:
        out[RANGE] = range
    if choices is not None:
        out[CHOICES] = tuple(choices)
    return out


def declared(
    default: Any = dataclasses.MISSING,
    *,
    role: Role | None = None,
    added: Added | None = None,
    range: Range | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with ``default`` and its declarations."""
    return dataclasses.field(default=default, metadata=metadata(role, added, range, choices))


def range_problem(key: str, value: Any, allowed: Range, integer: bool, nullable: bool) -> str | None:
    """The error for ``value`` of ``key`` outside ``allowed`` (each element of a list), or None."""
    if value is None and nullable:
        return None
    values = value if isinstance(value, (list, tuple)) else [value]
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not allowed.holds(v):
            shown = f"{key}[{i}]" if isinstance(value, (list, tuple)) else key
            kind = "an integer" if integer else "a finite number"
            return f"{shown}: must be {kind} {allowed}{' or null' if nullable else ''} (got {v!r})"
    return None


def choice_problem(key: str, value: Any, choices: tuple[str, ...]) -> str | None:
    """The error for ``value`` of ``key`` not among ``choices``, or None."""
    return None if value in choices else f"{key}: must be one of {list(choices)} (got {value!r})"


def check(settings: Any, prefix: str) -> None:
    """Raise ConfigError for the first field of the dataclass ``settings`` outside its declared
    range or choices, named ``<prefix>.<field>``."""
    cls: Any = type(settings)
    for f, integer, nullable in _declared_fields(cls):
        key, value = f"{prefix}.{f.name}", getattr(settings, f.name)
        if RANGE in f.metadata:
            problem = range_problem(key, value, f.metadata[RANGE], integer, nullable)
        else:
            problem = choice_problem(key, value, f.metadata[CHOICES])
        if problem is not None:
            raise ConfigError(problem)


@functools.cache
def _declared_fields(cls: Any) -> list[tuple[dataclasses.Field, bool, bool]]:
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if RANGE in f.metadata or CHOICES in f.metadata]
    return [(f, *number_kind(hints[f.name])) for f in fields]


def number_kind(hint: Any) -> tuple[bool, bool]:
    """(whether the type is an integer type, whether it admits None), looking through Optional and lists."""
    args = typing.get_args(hint) or (hint,)
    nullable = type(None) in args
    inner = [a for a in args if a is not type(None)]
    if len(inner) == 1 and typing.get_origin(inner[0]) in (list, tuple):
        inner = list(typing.get_args(inner[0])[:1])
    return inner == [int], nullable
